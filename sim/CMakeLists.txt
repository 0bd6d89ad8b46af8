# pbd::sim — synthetic devices: the glove, the magnetic fingertip tracker, the
# stereo scene renderer (plain image structs, no OpenCV); the kinematic robot follows.
pbd_library(sim
  SOURCES src/glove.cpp src/tracker.cpp src/stereo_scene.cpp src/stereo_renderer.cpp src/task_script.cpp
          src/assembly.cpp
  DEPS pbd::api Eigen3::Eigen Threads::Threads)
