# Tests (GoogleTest through CTest) and benchmarks (Google Benchmark).
# Every test binary gets its own DDS domain through PBD_DDS_DOMAIN so that
# `ctest -j` runs, and parallel CI jobs on one host, never see each other.
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)

add_library(pbd_test_support STATIC support/process.cpp support/openapi.cpp support/json_schema.cpp support/netns.cpp)
target_include_directories(pbd_test_support PUBLIC support)
target_link_libraries(pbd_test_support PUBLIC yaml-cpp nlohmann_json::nlohmann_json)
pbd_target_defaults(pbd_test_support)

set(PBD_DDS_URI "file://${PROJECT_SOURCE_DIR}/deploy/dds/cyclonedds-loopback.xml")
# Test domains start here; PBD_TEST_DOMAIN_BASE moves the whole range (for
# two test runs on one host at once).
set(PBD_TEST_DOMAIN_BASE 100 CACHE STRING "first DDS domain id used by tests")
set_property(GLOBAL PROPERTY PBD_NEXT_DOMAIN ${PBD_TEST_DOMAIN_BASE})

# pbd_test(<name> SOURCES ... DEPS ...): one test binary, one CTest test.
function(pbd_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} pbd_test_support GTest::gtest_main)
  pbd_target_defaults(${name})
  target_compile_definitions(${name} PRIVATE
    PBD_BIN_DIR="${PROJECT_BINARY_DIR}/services"
    PBD_TEST_LOG_DIR="${PROJECT_BINARY_DIR}/test-logs/${name}"
    PBD_OPENAPI_SPEC="${PROJECT_SOURCE_DIR}/api/openapi.yaml"
    PBD_CONFIG_DOC="${PROJECT_SOURCE_DIR}/docs/configuration.md")
  get_property(domain GLOBAL PROPERTY PBD_NEXT_DOMAIN)
  math(EXPR next "${domain} + 1")
  set_property(GLOBAL PROPERTY PBD_NEXT_DOMAIN ${next})
  add_test(NAME ${name} COMMAND ${name})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  # Labelled by the folder of its first source (api, perception, planning,
  # integration, e2e, ...): `ctest --test-dir build -L planning` runs one area.
  list(GET ARG_SOURCES 0 first_source)
  get_filename_component(area "${first_source}" DIRECTORY)
  set_tests_properties(${name} PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${area}"
    ENVIRONMENT "PBD_DDS_DOMAIN=${domain};CYCLONEDDS_URI=${PBD_DDS_URI}")
endfunction()

pbd_test(api_health_test SOURCES api/health_test.cpp DEPS pbd::api nlohmann_json::nlohmann_json)
pbd_test(api_task_model_test SOURCES api/task_model_test.cpp DEPS pbd::api nlohmann_json::nlohmann_json yaml-cpp)
target_compile_definitions(api_task_model_test PRIVATE PBD_SCHEMA_DIR="${PROJECT_SOURCE_DIR}/api/schemas")
pbd_test(api_json_reader_test SOURCES api/json_reader_test.cpp DEPS pbd::api nlohmann_json::nlohmann_json)
pbd_test(api_scene_test SOURCES api/scene_test.cpp DEPS pbd::api nlohmann_json::nlohmann_json yaml-cpp)
target_compile_definitions(api_scene_test PRIVATE PBD_SCHEMA_DIR="${PROJECT_SOURCE_DIR}/api/schemas")
pbd_test(common_config_test SOURCES common/config_test.cpp DEPS pbd::common)
pbd_test(common_health_table_test SOURCES common/health_table_test.cpp DEPS pbd::common)
pbd_test(common_dds_test SOURCES common/dds_test.cpp DEPS pbd::common)
pbd_test(integration_services_test SOURCES integration/services_test.cpp
  DEPS PkgConfig::HTTPLIB TIMEOUT 600)
add_dependencies(integration_services_test
  pbd-perception pbd-learning pbd-motion pbd-devices pbd-gateway)
# The gateway's plain-C++ parts (token file, state boards), compiled in.
pbd_test(gateway_units_test SOURCES services/gateway/gateway_units_test.cpp
 
 
 DEPS pbd::service::gateway pbd::api nlohmann_json::nlohmann_json)
target_include_directories(gateway_units_test PRIVATE ${PROJECT_SOURCE_DIR}/services/gateway)
# The gateway alone, with the test as the other services' DDS side
# (integration/gateway_fixture.hpp), one binary per resource; and pbdctl.
foreach(part server models jobs demonstrations plans pbdctl)
  pbd_test(integration_gateway_${part}_test SOURCES integration/gateway_${part}_test.cpp
   DEPS pbd::bundle pbd::sim::demonstration pbd::store pbd::common pbd_test_postgres PkgConfig::PQXX PkgConfig::HTTPLIB TIMEOUT 600)
  target_compile_definitions(integration_gateway_${part}_test PRIVATE PBD_SCHEMA_DIR="${PROJECT_SOURCE_DIR}/api/schemas")
  add_dependencies(integration_gateway_${part}_test pbd-gateway pbdctl)
endforeach()

# Benchmarks: run with `build/tests/dds_round_trip_bench` (not part of ctest:
# they measure, they do not assert).
add_executable(dds_round_trip_bench bench/dds_round_trip_bench.cpp)
target_link_libraries(dds_round_trip_bench PRIVATE pbd::common benchmark::benchmark)
pbd_target_defaults(dds_round_trip_bench)
target_compile_definitions(dds_round_trip_bench PRIVATE PBD_DDS_URI="${PBD_DDS_URI}")

pbd_test(learning_hmm_test SOURCES learning/hmm/hmm_test.cpp DEPS pbd::learning::gestures pbd::learning::hmm )
add_executable(hmm_bench bench/hmm_bench.cpp)
target_link_libraries(hmm_bench PRIVATE pbd::learning::hmm benchmark::benchmark)
pbd_target_defaults(hmm_bench)
pbd_test(learning_grasp_test SOURCES learning/grasps/grasp_test.cpp DEPS pbd::learning::grasps pbd::sim::devices )
target_compile_definitions(learning_grasp_test PRIVATE PBD_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
pbd_test(sim_tracker_test SOURCES sim/devices/tracker_test.cpp DEPS pbd::sim::devices )
pbd_test(sim_glove_test SOURCES sim/devices/glove_test.cpp DEPS pbd::sim::devices )
pbd_test(learning_spotter_test SOURCES learning/gestures/spotter_test.cpp DEPS pbd::learning::gestures pbd::sim::devices )
add_executable(spotter_bench bench/spotter_bench.cpp)
target_link_libraries(spotter_bench PRIVATE pbd::learning::gestures pbd::sim::devices benchmark::benchmark)
pbd_target_defaults(spotter_bench)
pbd_test(sim_stereo_renderer_test SOURCES sim/stereo/stereo_renderer_test.cpp DEPS pbd::sim::stereo )
add_executable(stereo_render_bench bench/stereo_render_bench.cpp)
target_link_libraries(stereo_render_bench PRIVATE pbd::sim::stereo benchmark::benchmark)
pbd_target_defaults(stereo_render_bench)
pbd_test(perception_calibration_test SOURCES perception/stereo/calibration_test.cpp DEPS pbd::perception::error pbd::perception::stereo pbd::sim::stereo )
target_compile_definitions(perception_calibration_test PRIVATE PBD_OPENCV_SAMPLES_DIR="/usr/share/doc/opencv-doc/examples/data")
pbd_test(perception_table_map_test SOURCES perception/scene/table_map_test.cpp DEPS pbd::perception::error pbd::perception::objects pbd::perception::scene pbd::sim::stereo octomap octomath)
pbd_test(perception_depth_test SOURCES perception/stereo/depth_test.cpp DEPS pbd::perception::error pbd::perception::scene pbd::perception::stereo pbd::sim::stereo )
pbd_test(perception_table_test SOURCES perception/scene/table_test.cpp DEPS pbd::perception::error pbd::perception::scene pbd::perception::stereo pbd::sim::stereo )
# Perception benchmarks (OpenCV and OctoMap used directly for the baselines).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc calib3d)
target_link_libraries(perception_depth_test PRIVATE opencv_core)  # cv::setNumThreads: the same depth on any thread count
find_package(octomap REQUIRED)
add_executable(depth_bench bench/depth_bench.cpp)
target_link_libraries(depth_bench PRIVATE pbd::perception::scene pbd::perception::stereo pbd::sim::stereo benchmark::benchmark opencv_core opencv_imgproc opencv_calib3d)
pbd_target_defaults(depth_bench)
add_executable(octomap_bench bench/octomap_bench.cpp)
target_link_libraries(octomap_bench PRIVATE pbd::perception::scene pbd::perception::stereo pbd::sim::stereo benchmark::benchmark octomap octomath)
pbd_target_defaults(octomap_bench)
pbd_test(perception_pipeline_test SOURCES perception/scene/pipeline_test.cpp DEPS pbd::perception::scene pbd::sim::stereo )
pbd_test(perception_evaluation_test SOURCES perception/scene/evaluation_test.cpp DEPS pbd::perception::error pbd::perception::scene )

# Planning: robot files in data/robot, injected as paths.
set(PBD_ROBOT_DIR "${PROJECT_SOURCE_DIR}/data/robot")
add_library(pbd_test_planning STATIC support/robot_fixture.cpp support/scene_fixture.cpp)
target_include_directories(pbd_test_planning PUBLIC support)
target_link_libraries(pbd_test_planning PUBLIC pbd::planning::collision GTest::gtest)
target_compile_definitions(pbd_test_planning PRIVATE PBD_ROBOT_DIR="${PBD_ROBOT_DIR}")
pbd_target_defaults(pbd_test_planning)
# Plain FCL, the reference the collision checker and the planner's paths are
# checked against (collision_test, planner_test, planning_bench).
find_package(fcl 0.7 REQUIRED)
add_library(pbd_test_reference_checker STATIC support/reference_checker.cpp)
target_include_directories(pbd_test_reference_checker PUBLIC support)
target_link_libraries(pbd_test_reference_checker PUBLIC pbd::planning::collision pbd::planning::robot PRIVATE fcl)
pbd_target_defaults(pbd_test_reference_checker)
# pbd_planning_test(<name> <part> DEPS...): tests/planning/<part>/<name>.cpp
# with the robot and scene fixtures.
function(pbd_planning_test name part)
  pbd_test(${name} SOURCES planning/${part}/${name}.cpp
    DEPS pbd_test_planning ${OCTOMAP_LIBRARIES} ${ARGN})
  target_compile_definitions(${name} PRIVATE PBD_ROBOT_DIR="${PBD_ROBOT_DIR}")
  target_include_directories(${name} SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
endfunction()
pbd_planning_test(robot_model_test robot pbd::planning::error pbd::planning::robot)
pbd_planning_test(kinematics_test robot pbd::planning::error pbd::planning::robot)
pbd_planning_test(grasp_test tasks pbd::planning::robot pbd::planning::tasks)
pbd_planning_test(collision_test collision pbd_test_reference_checker pbd::planning::collision pbd::planning::error pbd::planning::robot)
pbd_planning_test(trajectory_test motion pbd::planning::error pbd::planning::motion pbd::planning::robot)
pbd_planning_test(planner_test motion pbd_test_reference_checker pbd::planning::collision pbd::planning::error pbd::planning::motion pbd::planning::robot)
pbd_planning_test(fallback_test tasks pbd::planning::collision pbd::planning::error pbd::planning::robot pbd::planning::tasks)
pbd_planning_test(task_planner_test tasks pbd::learning::behaviour pbd::planning::collision pbd::planning::error pbd::planning::robot pbd::planning::tasks pbd::sim::devices)
target_compile_definitions(task_planner_test PRIVATE PBD_SCHEMA_DIR="${PROJECT_SOURCE_DIR}/api/schemas")
pbd_planning_test(guarded_move_test motion pbd::learning::behaviour pbd::planning::error pbd::planning::motion pbd::planning::robot pbd::sim::devices)
# pbd's planner against plain OMPL RRTConnect + FCL defaults (the baseline
# uses OMPL directly, so it links OMPL itself).
add_executable(planning_bench bench/planning_bench.cpp)
target_link_libraries(planning_bench PRIVATE pbd_test_reference_checker pbd::planning::collision pbd::planning::motion pbd::planning::robot benchmark::benchmark ${OMPL_LIBRARIES})
target_include_directories(planning_bench SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
target_compile_definitions(planning_bench PRIVATE PBD_ROBOT_DIR="${PBD_ROBOT_DIR}")
pbd_target_defaults(planning_bench)
# Model store (issue 7): SQLite and a real PostgreSQL server that the test
# starts itself (tests/support/postgres_server.hpp).
add_library(pbd_test_postgres STATIC support/postgres_server.cpp)
target_include_directories(pbd_test_postgres PUBLIC support)
target_link_libraries(pbd_test_postgres PUBLIC pbd_test_support PRIVATE PkgConfig::PQXX)
pbd_target_defaults(pbd_test_postgres)
pbd_test(learning_model_store_test SOURCES store/model_store_test.cpp store/store_backends_test.cpp
 DEPS pbd::store pbd_test_postgres SQLite::SQLite3 PkgConfig::PQXX TIMEOUT 600)
pbd_test(learning_task_model_test SOURCES learning/tasks/task_model_test.cpp DEPS pbd::learning::tasks pbd::sim::devices )
pbd_test(learning_session_test SOURCES learning/session/session_test.cpp DEPS pbd::bundle pbd::learning::gestures pbd::learning::session pbd::sim::demonstration pbd::sim::devices )
target_compile_definitions(learning_session_test PRIVATE PBD_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
add_executable(model_store_bench bench/model_store_bench.cpp)
target_link_libraries(model_store_bench PRIVATE pbd::store pbd_test_postgres benchmark::benchmark SQLite::SQLite3 PkgConfig::PQXX)
pbd_target_defaults(model_store_bench)
# Behaviour level (issue 8): contacts, DOF analysis, sub-skills; assembly simulator.
pbd_test(learning_behaviour_test SOURCES learning/behaviour/behaviour_test.cpp DEPS pbd::learning::behaviour pbd::sim::devices pbd::store nlohmann_json::nlohmann_json)
pbd_test(sim_assembly_test SOURCES sim/devices/assembly_test.cpp DEPS pbd::learning::behaviour pbd::sim::devices )
# Object models (issue 5): hue and colour co-occurrence histograms, vote matrix, localisation, recognition.
pbd_test(perception_colour_histograms_test SOURCES perception/objects/colour_histograms_test.cpp DEPS pbd::perception::error pbd::perception::objects pbd::perception::scene pbd::perception::stereo pbd::sim::stereo )
pbd_test(perception_object_recognition_test SOURCES perception/objects/object_recognition_test.cpp
 DEPS pbd::perception::error pbd::perception::objects pbd::service::eval )
add_executable(cch_bench bench/cch_bench.cpp)
target_link_libraries(cch_bench PRIVATE pbd::perception::objects pbd::perception::scene pbd::sim::stereo benchmark::benchmark)
pbd_target_defaults(cch_bench)
pbd_test(perception_object_localisation_test SOURCES perception/objects/object_localisation_test.cpp DEPS pbd::perception::attention pbd::perception::error pbd::perception::objects pbd::perception::scene pbd::sim::stereo )
pbd_test(perception_photos_eval_test SOURCES services/eval/photos_eval_test.cpp
 DEPS pbd::service::eval nlohmann_json::nlohmann_json)
target_include_directories(perception_photos_eval_test PRIVATE ${PROJECT_SOURCE_DIR}/services/eval)
target_compile_definitions(perception_photos_eval_test PRIVATE PBD_OPENCV_SAMPLES_DIR="/usr/share/doc/opencv-doc/examples/data")
pbd_test(perception_motion_test SOURCES perception/objects/motion_test.cpp DEPS pbd::perception::error pbd::perception::objects pbd::perception::scene pbd::sim::stereo )
pbd_test(perception_template_matching_test SOURCES perception/objects/template_matching_test.cpp DEPS pbd::perception::error pbd::perception::objects pbd::sim::stereo )
# 3D template matching against pcl::IterativeClosestPoint (the baseline uses PCL's registration directly).
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree registration)
add_executable(template_matching_bench bench/template_matching_bench.cpp)
target_link_libraries(template_matching_bench PRIVATE pbd::perception::objects pbd::sim::stereo benchmark::benchmark ${PCL_LIBRARIES})
target_include_directories(template_matching_bench SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
pbd_target_defaults(template_matching_bench)
# (PCL registration headers inlined through Eigen trip GCC 12's -Warray-bounds)
target_compile_options(template_matching_bench PRIVATE -Wno-array-bounds)
pbd_test(integration_learning_service_test SOURCES integration/learning_service_test.cpp
 DEPS pbd::bundle pbd::sim::demonstration pbd::sim::devices pbd::store pbd::common TIMEOUT 600)
add_dependencies(integration_learning_service_test pbd-learning)
# Demonstration bundles (issue 9): format, reader, writer, tar; pbd-devices playback.
pbd_test(sim_bundle_test SOURCES bundle/bundle_test.cpp DEPS pbd::bundle pbd::sim::demonstration pbd::sim::devices nlohmann_json::nlohmann_json)
pbd_test(sim_demonstration_test SOURCES sim/demonstration/demonstration_test.cpp
  DEPS pbd::sim::demonstration pbd::learning::grasps nlohmann_json::nlohmann_json)
pbd_test(integration_devices_test SOURCES integration/devices_test.cpp DEPS pbd::bundle pbd::sim::devices pbd::sim::stereo pbd::common TIMEOUT 300)
add_dependencies(integration_devices_test pbd-devices)
target_compile_definitions(sim_bundle_test PRIVATE PBD_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
# pbd-devices playback speed (rate 0, reader attached) against plain DDS writes.
add_executable(devices_playback_bench bench/devices_playback_bench.cpp)
target_include_directories(devices_playback_bench PRIVATE bench support)
target_link_libraries(devices_playback_bench PRIVATE pbd::service::devices pbd::common benchmark::benchmark)
pbd_target_defaults(devices_playback_bench)
target_compile_definitions(devices_playback_bench PRIVATE PBD_DDS_URI="${PBD_DDS_URI}" PBD_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
# Attention-point analysis and scene tracker (issue 9, pbd-perception), with the service's rendered object library.
pbd_test(perception_attention_test SOURCES perception/attention/attention_test.cpp
 DEPS pbd::bundle pbd::perception::attention pbd::perception::objects pbd::perception::scene pbd::perception::stereo pbd::perception::tracking pbd::service::perception pbd::sim::stereo nlohmann_json::nlohmann_json TIMEOUT 600)
target_include_directories(perception_attention_test PRIVATE ${PROJECT_SOURCE_DIR}/services/perception)
target_compile_definitions(perception_attention_test PRIVATE PBD_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
pbd_test(integration_perception_test SOURCES integration/perception_test.cpp DEPS pbd::sim::stereo pbd::common nlohmann_json::nlohmann_json TIMEOUT 600)
add_dependencies(integration_perception_test pbd-perception)
pbd_test(perception_frame_ring_test SOURCES services/perception/frame_ring_test.cpp DEPS pbd::service::perception pbd::api)
target_include_directories(perception_frame_ring_test PRIVATE ${PROJECT_SOURCE_DIR}/services/perception)
add_executable(attention_bench bench/attention_bench.cpp)
target_link_libraries(attention_bench PRIVATE pbd::perception::attention pbd::perception::scene pbd::perception::tracking pbd::service::perception pbd::sim::stereo benchmark::benchmark)
target_include_directories(attention_bench PRIVATE ${PROJECT_SOURCE_DIR}/services/perception)
pbd_target_defaults(attention_bench)
# Task requests as pbd-motion serves them (issue 9): scene building, object
# matching, the plan document and its schema, the bundled pour in a new scene.
pbd_planning_test(task_request_test tasks pbd::learning::behaviour pbd::learning::tasks pbd::planning::robot pbd::planning::tasks pbd::sim::devices)
target_compile_definitions(task_request_test PRIVATE PBD_SCHEMA_DIR="${PROJECT_SOURCE_DIR}/api/schemas" PBD_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
# pbd-motion alone on DDS (issue 9): plan_task by stored model id, inline
# model, bad input, the current scene.
pbd_test(integration_motion_test SOURCES integration/motion_test.cpp
 DEPS pbd::learning::tasks pbd::sim::devices pbd::store pbd::common nlohmann_json::nlohmann_json TIMEOUT 600)
target_compile_definitions(integration_motion_test PRIVATE PBD_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
add_dependencies(integration_motion_test pbd-motion)

# GET /v1/models/{id} with wrk against a cpp-httplib hello world (not part of
# ctest: it measures). Starts the real pbd-gateway.
add_executable(gateway_wrk_bench bench/gateway_wrk_bench.cpp)
target_link_libraries(gateway_wrk_bench PRIVATE pbd::store pbd_test_support pbd_test_postgres PkgConfig::HTTPLIB)
pbd_target_defaults(gateway_wrk_bench)
target_compile_definitions(gateway_wrk_bench PRIVATE PBD_BIN_DIR="${PROJECT_BINARY_DIR}/services" PBD_DDS_URI="${PBD_DDS_URI}")
add_dependencies(gateway_wrk_bench pbd-gateway)
# End to end (issue 9): the five services in one network namespace, pbdctl and curl in another.
pbd_test(e2e_test SOURCES e2e/e2e_test.cpp DEPS pbd::store TIMEOUT 1200)
target_compile_definitions(e2e_test PRIVATE PBD_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
add_dependencies(e2e_test pbd-perception pbd-learning pbd-motion pbd-devices pbd-gateway pbdctl)
# Upload to stored model through the five services (issue 9 deliverable 11a).
add_executable(e2e_bench bench/e2e_bench.cpp)
target_link_libraries(e2e_bench PRIVATE pbd::bundle pbd::sim::demonstration pbd::sim::devices pbd_test_support benchmark::benchmark PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
target_include_directories(e2e_bench PRIVATE bench)
pbd_target_defaults(e2e_bench)
target_compile_definitions(e2e_bench PRIVATE PBD_BIN_DIR="${PROJECT_BINARY_DIR}/services" PBD_DDS_URI="${PBD_DDS_URI}")
add_dependencies(e2e_bench pbd-perception pbd-learning pbd-motion pbd-devices pbd-gateway)

pbd_test(integration_health_check_test SOURCES integration/health_check_test.cpp TIMEOUT 120)
pbd_test(support_process_test SOURCES support/process_test.cpp)
add_dependencies(integration_health_check_test pbd-motion pbd-learning pbd-devices pbd-gateway)
target_compile_definitions(integration_health_check_test PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The docs in step with the tree: the paper-section table's folders, every
# repository path the architecture and results documents name, no reference
# to files outside the repository.
pbd_test(docs_test SOURCES docs/docs_test.cpp)
target_compile_definitions(docs_test PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
