# pbd::planning::error — PlanningError (field and value of bad input).
pbd_library(planning_error SOURCES src/error.cpp DEPS pbd::api)
