# pbd::learning::tasks — rough task model, attention points, abstraction, merge.
pbd_library(learning_tasks
  SOURCES src/rough_model.cpp src/abstraction.cpp src/merge.cpp
  DEPS pbd::learning::gestures)
