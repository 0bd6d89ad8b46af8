#pragma once

// One task request, whole, as pbd-motion serves it (and as a test or a
// command-line tool can run it without DDS): the planning scene of the new
// scene, the binding of the model's objects in it, plan_task() with the
// priority fallbacks, the check by kinematic execution, the plan document.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "pbd/api/objects.hpp"
#include "pbd/api/result.hpp"
#include "pbd/api/scene.hpp"
#include "pbd/api/task_model.hpp"
#include "pbd/planning/motion/planner.hpp"
#include "pbd/planning/tasks/plan_json.hpp"
#include "pbd/planning/tasks/task_planner.hpp"
#include "pbd/planning/tasks/task_scene.hpp"

namespace pbd::planning {

/// What stays the same between requests.
struct MotionSetup {
  const RobotModel* robot = nullptr;            ///< must outlive the calls
  const api::ObjectCatalog* catalog = nullptr;  ///< must outlive the calls
  TableSetup table;
  Eigen::VectorXd start;  ///< full robot state every plan starts from
  TaskPlannerOptions planner;
  MatchOptions match;
  PlanJsonOptions json;
  double goal_tolerance = 0.03;  ///< m, horizontal, for the execution check
  /// Most actions a request may plan (each takes up to a few motion
  /// budgets): a bound on how long one request can hold the planner.
  std::size_t max_actions = 100;
};

/// A plan that was made (complete or not: see `complete`).
struct PlanOutcome {
  std::string plan_json;                  ///< the plan document (plan_json.hpp), compact JSON text
  bool complete = false;                  ///< every action planned
  bool goal_reached = false;              ///< the execution check passed
  std::vector<std::string> fallbacks;     ///< fallback_sentences()
  std::vector<std::string> explanations;  ///< one per action
  double planning_time_s = 0;             ///< plan_task() wall time
};

/// Plans `task` in `scene`. A scene without the model's objects is the
/// expected failure MatchFailure. Throws api::InputError naming the field
/// for a bad scene (build_scene), "model.actions" for more than
/// max_actions actions, and PlanningError for bad input to the planner (an
/// empty task: "model.actions"; a scene object that overlaps the robot at
/// `setup.start`: "scene.objects[i]"; a start in collision).
[[nodiscard]] api::Result<PlanOutcome, MatchFailure> plan_request(
    MotionPlanner& planner, const MotionSetup& setup, const api::TaskModel& task,
    const api::SceneDescription& scene, const std::string& plan_id,
    const std::string& scene_source = "request");

}  // namespace pbd::planning
