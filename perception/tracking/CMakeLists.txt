# pbd::perception::tracking — the scene tracker (objects placed and moved over time).
pbd_library(perception_tracking SOURCES src/scene_tracker.cpp DEPS pbd::perception::attention)
