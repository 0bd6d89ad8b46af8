# pbd::learning — HMM library, gesture spotting, grasp recognition, task models, model store.
# Filled by the hand-action and task-model issues; an interface target until then.
add_library(pbd_learning INTERFACE)
add_library(pbd::learning ALIAS pbd_learning)
target_link_libraries(pbd_learning INTERFACE pbd::api)
