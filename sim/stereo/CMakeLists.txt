# pbd::sim::stereo — the stereo scene and its renderer.
pbd_library(sim_stereo
  SOURCES src/stereo_scene.cpp src/stereo_renderer.cpp
  DEPS pbd::api Eigen3::Eigen Threads::Threads)
