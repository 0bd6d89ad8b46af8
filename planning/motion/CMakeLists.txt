# pbd::planning::motion — OMPL planning, time parameterisation, guarded moves.
pbd_library(planning_motion
  SOURCES src/group_checker.cpp src/checker_cache.cpp src/group_space.cpp src/planner.cpp
          src/trajectory.cpp src/guarded_move.cpp
  DEPS pbd::planning::collision
  PRIVATE_DEPS ${OMPL_LIBRARIES})
target_include_directories(pbd_planning_motion SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
