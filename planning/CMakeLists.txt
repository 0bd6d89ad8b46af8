# planning/: performing a task model in a new scene (one library per folder).
#   error/      PlanningError
#   robot/      URDF robot model, forward and inverse kinematics
#   collision/  the planning scene, octomap voxels, FCL collision checking
#   motion/     OMPL motion planning, time parameterisation, guarded moves
#   tasks/      the task planner: grasps, fallbacks, the plan document
# urdfdom, tinyxml2, FCL and OMPL stay private; only collision/octomap_voxels.hpp
# includes OctoMap.
find_package(urdfdom REQUIRED)
find_package(fcl 0.7 REQUIRED)
find_package(octomap REQUIRED)
find_package(ompl REQUIRED)
pkg_check_modules(TINYXML2 REQUIRED IMPORTED_TARGET tinyxml2)
add_subdirectory(error)
add_subdirectory(robot)
add_subdirectory(collision)
add_subdirectory(motion)
add_subdirectory(tasks)
