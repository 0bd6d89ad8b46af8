# pbd::learning::gestures — glove features and online gesture spotting.
pbd_library(learning_gestures
  SOURCES src/glove_features.cpp src/spotter.cpp src/spotter_training.cpp
  DEPS pbd::learning::hmm
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
