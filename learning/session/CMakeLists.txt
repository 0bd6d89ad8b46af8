# pbd::learning::session — one demonstration session: streams in, task model out.
pbd_library(learning_session
  SOURCES src/session.cpp
  DEPS pbd::learning::tasks pbd::learning::grasps pbd::learning::gestures)
