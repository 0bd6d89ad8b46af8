# pbd::sim::demonstration — a performed task script rendered into a bundle.
pbd_library(sim_demonstration
  SOURCES src/demonstration.cpp
  DEPS pbd::sim::devices pbd::sim::stereo pbd::bundle
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
