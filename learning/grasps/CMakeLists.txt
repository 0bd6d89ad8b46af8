# pbd::learning::grasps — grasp recognition from fingertip-tracker streams.
pbd_library(learning_grasps
  SOURCES src/grasp.cpp
  DEPS pbd::learning::hmm
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
