# pbd::perception::stereo — stereo calibration, rectification and depth.
pbd_library(perception_stereo
  SOURCES src/calibration.cpp src/depth.cpp src/range_sgm.cpp
  DEPS pbd::perception::error Eigen3::Eigen
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_calib3d opencv_imgcodecs)
