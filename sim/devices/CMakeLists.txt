# pbd::sim::devices — the simulated data glove and fingertip tracker, task scripts, assembly.
pbd_library(sim_devices
  SOURCES src/glove.cpp src/tracker.cpp src/task_script.cpp src/assembly.cpp
  DEPS pbd::api Eigen3::Eigen)
