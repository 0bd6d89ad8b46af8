add_subdirectory(common)

pbd_executable(pbd-learning SOURCES learning/main.cpp learning/job.cpp learning/job_runner.cpp learning/report.cpp
  DEPS pbd::common pbd::learning nlohmann_json::nlohmann_json)
pbd_executable(pbd-perception SOURCES perception/main.cpp perception/perception_node.cpp perception/frame_ring.cpp perception/object_library.cpp
  DEPS pbd::common pbd::perception pbd::sim nlohmann_json::nlohmann_json)
pbd_executable(pbd-motion SOURCES motion/main.cpp DEPS pbd::common pbd::planning pbd::learning nlohmann_json::nlohmann_json)
pbd_executable(pbd-devices SOURCES devices/main.cpp devices/player.cpp DEPS pbd::common pbd::sim)
pbd_executable(pbd-gateway SOURCES gateway/main.cpp gateway/http_api.cpp gateway/auth.cpp
  gateway/board.cpp gateway/metrics.cpp gateway/bundle_intake.cpp gateway/plan_report.cpp
  DEPS pbd::common pbd::learning pbd::sim nlohmann_json::nlohmann_json PkgConfig::HTTPLIB prometheus-cpp::core)
pbd_executable(pbdctl SOURCES pbdctl/main.cpp
  DEPS pbd::api pbd::learning pbd::sim CLI11::CLI11 nlohmann_json::nlohmann_json PkgConfig::HTTPLIB)
pbd_executable(pbd-eval SOURCES eval/main.cpp eval/stereo_eval.cpp eval/objects_eval.cpp eval/bundle_cmd.cpp eval/session_grasps_eval.cpp eval/photos_eval.cpp DEPS pbd::learning pbd::perception pbd::sim CLI11::CLI11 nlohmann_json::nlohmann_json)
