# pbd::planning — URDF robot model, kinematics, FCL collision, OMPL planning, fallback executor.
# Filled by the motion-planning issue; an interface target until then.
add_library(pbd_planning INTERFACE)
add_library(pbd::planning ALIAS pbd_planning)
target_link_libraries(pbd_planning INTERFACE pbd::api)
