# pbd::planning — URDF robot model, kinematics, grasp poses, FCL collision,
# OMPL planning, time parameterisation. urdfdom, tinyxml2, FCL, OctoMap and
# OMPL stay private: the public headers use Eigen and pbd's own types only
# (an octomap::OcTree is only forward-declared).
find_package(urdfdom REQUIRED)
find_package(fcl 0.7 REQUIRED)
find_package(octomap REQUIRED)
find_package(ompl REQUIRED)
pkg_check_modules(TINYXML2 REQUIRED IMPORTED_TARGET tinyxml2)

pbd_library(planning
  SOURCES src/error.cpp src/geometry.cpp src/robot_model.cpp src/kinematics.cpp src/grasp.cpp src/scene.cpp src/collision.cpp src/trajectory.cpp src/planner.cpp src/fallback.cpp src/task_planner.cpp src/guarded_move.cpp src/task_scene.cpp src/plan_json.cpp src/plan_request.cpp
  DEPS pbd::api Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS urdfdom::urdfdom_model PkgConfig::TINYXML2 fcl ${OCTOMAP_LIBRARIES} ${OMPL_LIBRARIES})
target_include_directories(pbd_planning SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS} ${OMPL_INCLUDE_DIRS})
