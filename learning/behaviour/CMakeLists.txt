# pbd::learning::behaviour — polyhedral contacts, DOF analysis, sub-skills.
pbd_library(learning_behaviour
  SOURCES src/polyhedron.cpp src/contact.cpp src/dof.cpp src/behaviour.cpp
  DEPS pbd::api Eigen3::Eigen)
