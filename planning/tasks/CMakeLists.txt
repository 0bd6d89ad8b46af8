# pbd::planning::tasks — the task planner: grasp poses, attribute fallbacks,
# the task scene, plan requests and the plan document.
pbd_library(planning_tasks
  SOURCES src/grasp.cpp src/fallback.cpp src/task_planner.cpp src/release.cpp src/pour.cpp
          src/hand_over.cpp src/execute.cpp src/task_scene.cpp src/plan_json.cpp src/plan_request.cpp
  DEPS pbd::planning::motion nlohmann_json::nlohmann_json)
