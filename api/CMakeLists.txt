# pbd::api — domain types and JSON codecs shared by every library and service.
# The DDS IDL in api/idl/ is compiled by services/common (the only code that
# includes Cyclone DDS); api itself depends on Eigen and nlohmann-json only.
configure_file(src/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/pbd/api/version.hpp @ONLY)
pbd_library(api
  SOURCES src/error.cpp src/format.cpp src/hand.cpp src/health.cpp src/html.cpp src/json_reader.cpp
          src/model_json.cpp src/model_validate.cpp src/objects.cpp src/scene_json.cpp
          src/task_model.cpp
  DEPS Eigen3::Eigen nlohmann_json::nlohmann_json)
target_include_directories(pbd_api PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/include)
target_compile_definitions(pbd_api PRIVATE PBD_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
