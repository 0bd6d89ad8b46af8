# pbd::perception::error — PerceptionError (field and value of bad input).
pbd_library(perception_error SOURCES src/error.cpp DEPS pbd::api)
