#pragma once

// The task execution planner: from a task model (issue 7's api::TaskModel:
// hand actions with priorities, the abstraction into steps with relations)
// and a new scene, the motions that perform it: approach, grasp, lift,
// transport, place, release, retreat; a pour tilts the held container over
// its target; a hand-over brings both hands together and passes the object.
// Each grasp and release is planned exactly first and with its
// lowest-priority attributes dropped when that fails (fallback.hpp); the
// report of each action says what was dropped and why. execute() replays the
// motions on the robot model, moving held objects with the hand, and checks
// the final scene against the task's relations.
//
// Frames: the task model's positions and relation offsets are in its table
// frame; `table` gives that frame in the robot's root frame.

#include <Eigen/Geometry>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pbd/api/task_model.hpp"
#include "pbd/planning/fallback.hpp"
#include "pbd/planning/planner.hpp"

namespace pbd::planning {

/// Scene object bound to each object model of the task (ObjectModel::id ->
/// Scene object name): what matching the models in the new scene found.
using ObjectBinding = std::map<std::string, std::string>;

enum class MotionKind { kApproach, kGrasp, kLift, kTransport, kPlace, kRelease, kRetreat, kPour, kHandOver };
/// "approach", "grasp", "lift", "transport", "place", "release", "retreat", "pour", "hand_over".
[[nodiscard]] std::string_view to_string(MotionKind k) noexcept;

/// One motion, and what happens in the scene when it ends.
struct TaskMotion {
  MotionKind kind = MotionKind::kApproach;
  int action = -1;                     ///< index into TaskModel::actions
  api::Hand hand = api::Hand::kRight;  ///< the hand that moves (for a hand-over: the giver)
  std::string object;                  ///< scene object acted on
  std::optional<Plan> plan;            ///< none for a motion of the fingers only (release)
  /// Hand joints set when the motion ends (closing on or opening from the object).
  std::vector<std::pair<int, double>> fingers;
  bool attach = false;  ///< the object is held by `hand` from the end of this motion
  bool detach = false;  ///< the object is put down (or passed on) at the end of this motion
  std::optional<api::Hand> receiver;  ///< hand-over: the hand that holds the object afterwards
};

/// What became of one hand action.
struct ActionReport {
  int action = -1;
  api::ActionSymbol symbol = api::ActionSymbol::kPowerGrasp;
  bool done = false;
  std::vector<DroppedAttribute> dropped;
  std::string explanation;  ///< for a person: what was done, what was dropped and why, or why not
};

struct TaskPlan {
  std::vector<TaskMotion> motions;     ///< in execution order
  std::vector<ActionReport> actions;   ///< one per action of the task model
  bool complete = false;               ///< every action done
  Eigen::VectorXd final_state;         ///< robot state after the last motion
};

struct TaskPlannerOptions {
  GraspActionOptions grasp;      ///< grasp fallbacks and the per-motion planner options
  double lift = 0.10;            ///< m the hand rises after a grasp and before a place
  double retreat = 0.10;         ///< m the hand backs off after a release
  double pour_tilt = 1.75;       ///< rad the container is tilted (100 degrees)
  double place_clearance = 0.002;///< m between a placed object and the table
};

/// Plans every action of `task` in order. A pour or hand-over of an object
/// no hand holds yet grasps it first, with the grasp's fallbacks (hands that
/// hold something are not used); a pour whose grasping hand cannot then
/// pour drops Hand and has the other arm take and pour (when Hand's
/// priority is below the action symbol's). A pour into an object the other
/// hand holds pours over it where that hand holds it. A release without a
/// reference object that cannot be done at the demonstrated place tries,
/// with Position dropped, the place as far from where the object was taken
/// in this scene as the demonstration put it. An action that cannot be planned
/// is reported and skipped (with the actions that depend on it: the release
/// of an object never grasped). Throws PlanningError kEmptyTask (no
/// actions), kUnknownObject (an action's object model not in `binding`, or
/// bound to a name not in `scene`), and what MotionPlanner throws for bad
/// input (a start in collision).
[[nodiscard]] TaskPlan plan_task(MotionPlanner& planner, const RobotModel& model, const api::TaskModel& task,
                                 const Scene& scene, const ObjectBinding& binding, const Eigen::Isometry3d& table,
                                 const Eigen::VectorXd& start, const TaskPlannerOptions& options = {});

/// Where a step's object should be relative to its reference, and where it
/// is. For a pour step: the container's centre relative to the target's at
/// the end of the tilt (expected zero: over it).
struct GoalCheck {
  int step = -1;                 ///< index into TaskModel::steps
  std::string object, reference; ///< scene objects
  Eigen::Vector3d expected = Eigen::Vector3d::Zero();  ///< offset from the reference, table frame, m (the model's)
  Eigen::Vector3d actual = Eigen::Vector3d::Zero();    ///< after execution
  double error = 0;              ///< horizontal distance between the two, m
  bool ok = false;
};

struct ExecutionResult {
  Scene scene;                   ///< the scene after the last motion
  Eigen::VectorXd final_state;
  std::vector<GoalCheck> goals;  ///< one per step with a reference object
  bool goal_reached = false;     ///< every goal check ok
};

/// Replays `plan` kinematically from `start` on `scene`: every trajectory
/// point is applied to the robot model, held objects move with the hand, the
/// scene changes at the motions' ends; then each relation of the task's
/// steps is checked within `tolerance` (m, horizontal).
[[nodiscard]] ExecutionResult execute(const RobotModel& model, const api::TaskModel& task, const Scene& scene,
                                      const ObjectBinding& binding, const Eigen::Isometry3d& table,
                                      const Eigen::VectorXd& start, const TaskPlan& plan, double tolerance = 0.03);

}  // namespace pbd::planning
