# pbd::sim — synthetic devices. So far: the magnetic fingertip tracker on a
# grasping hand; the glove, stereo scene renderer and kinematic robot follow.
pbd_library(sim
  SOURCES src/glove.cpp src/tracker.cpp src/task_script.cpp src/assembly.cpp
  DEPS pbd::api Eigen3::Eigen)
