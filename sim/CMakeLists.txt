# pbd::sim — synthetic glove, tracker, stereo scene renderer, kinematic robot.
# Filled by the hand-action and stereo issues; an interface target until then.
add_library(pbd_sim INTERFACE)
add_library(pbd::sim ALIAS pbd_sim)
target_link_libraries(pbd_sim INTERFACE pbd::api)
