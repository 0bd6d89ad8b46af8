# pbd::planning::robot — URDF robot model, forward and inverse kinematics.
pbd_library(planning_robot
  SOURCES src/geometry.cpp src/robot_model.cpp src/kinematics.cpp
  DEPS pbd::planning::error Eigen3::Eigen
  PRIVATE_DEPS urdfdom::urdfdom_model PkgConfig::TINYXML2)
