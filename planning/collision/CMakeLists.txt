# pbd::planning::collision — the planning scene (boxes, cylinders, octomap
# voxels) and FCL collision checking, time to contact, clearance.
pbd_library(planning_collision
  SOURCES src/scene.cpp src/sphere_cover.cpp src/bodies.cpp src/compiled_checker.cpp
          src/collision.cpp src/time_to_contact.cpp
  DEPS pbd::planning::robot ${OCTOMAP_LIBRARIES}
  PRIVATE_DEPS fcl)
# octomap_voxels.hpp includes OctoMap (as SYSTEM: not our warnings).
target_include_directories(pbd_planning_collision SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
