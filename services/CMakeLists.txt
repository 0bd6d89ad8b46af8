# services/: the processes. Each service's logic is a library of its own
# (pbd::service::<name>, headers beside the sources) that its tests link; its
# main.cpp only reads the command line and runs it.
add_subdirectory(common)

# pbd_service_library(<name> SOURCES ... DEPS ...): the logic of services/<name>/.
function(pbd_service_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  pbd_library(service_${name} SOURCES ${ARG_SOURCES} DEPS ${ARG_DEPS})
  target_include_directories(pbd_service_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/${name})
endfunction()

pbd_service_library(learning
  SOURCES learning/job.cpp learning/job_runner.cpp learning/job_steps.cpp learning/report.cpp
  DEPS pbd::common pbd::store pbd::learning::session nlohmann_json::nlohmann_json)
pbd_executable(pbd-learning SOURCES learning/main.cpp DEPS pbd::service::learning)

pbd_service_library(perception
  SOURCES perception/perception_node.cpp perception/frame_ring.cpp perception/object_library.cpp
  DEPS pbd::common pbd::perception::tracking pbd::sim::stereo nlohmann_json::nlohmann_json)
pbd_executable(pbd-perception SOURCES perception/main.cpp DEPS pbd::service::perception)

pbd_service_library(motion
  SOURCES motion/motion_service.cpp
  DEPS pbd::common pbd::planning::tasks pbd::store nlohmann_json::nlohmann_json)
pbd_executable(pbd-motion SOURCES motion/main.cpp DEPS pbd::service::motion)

pbd_service_library(devices
  SOURCES devices/player.cpp
  DEPS pbd::common pbd::bundle pbd::sim::demonstration)
pbd_executable(pbd-devices SOURCES devices/main.cpp DEPS pbd::service::devices)

pbd_service_library(gateway
  SOURCES gateway/gateway_node.cpp gateway/http_api.cpp gateway/http_context.cpp
          gateway/model_routes.cpp gateway/job_routes.cpp gateway/plan_routes.cpp
          gateway/scene_routes.cpp gateway/auth.cpp gateway/board.cpp gateway/metrics.cpp
          gateway/bundle_intake.cpp gateway/plan_report.cpp
  DEPS pbd::common pbd::store pbd::bundle nlohmann_json::nlohmann_json PkgConfig::HTTPLIB
       prometheus-cpp::core)
pbd_executable(pbd-gateway SOURCES gateway/main.cpp DEPS pbd::service::gateway)

pbd_service_library(pbdctl
  SOURCES pbdctl/client.cpp pbdctl/commands.cpp
  DEPS pbd::api pbd::bundle pbd::learning::tasks nlohmann_json::nlohmann_json
       PkgConfig::HTTPLIB)
pbd_executable(pbdctl SOURCES pbdctl/main.cpp DEPS pbd::service::pbdctl CLI11::CLI11)

pbd_service_library(eval
  SOURCES eval/stereo_eval.cpp eval/objects_eval.cpp eval/bundle_cmd.cpp
          eval/session_grasps_eval.cpp eval/photos_eval.cpp eval/grasps_eval.cpp
          eval/gestures_eval.cpp eval/tasks_eval.cpp
  DEPS pbd::learning::session pbd::perception::attention pbd::sim::demonstration CLI11::CLI11
       nlohmann_json::nlohmann_json)
pbd_executable(pbd-eval SOURCES eval/main.cpp DEPS pbd::service::eval CLI11::CLI11)
