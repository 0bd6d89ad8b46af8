#pragma once

// The plan document: what plan_task() and execute() give for one task
// request, as JSON (schema api/schemas/plan.schema.json, schema Plan of
// api/openapi.yaml). Per action: the motions (kind, hand, object,
// trajectory shaped like ROS 2 trajectory_msgs/JointTrajectory; a
// guarded_move also its sub-skill: kind, direction, stop, travel), the
// attributes dropped and why in words, success; the object binding; the
// check by kinematic execution with its goal errors. Trajectories are
// thinned to at most PlanJsonOptions::max_points points each so that a plan
// stays tens of kilobytes, not megabytes.

#include <Eigen/Geometry>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

#include "pbd/api/task_model.hpp"
#include "pbd/planning/robot/robot_model.hpp"
#include "pbd/planning/tasks/task_planner.hpp"
#include "pbd/planning/tasks/task_scene.hpp"

namespace pbd::planning {

/// Format name and version the document carries ("format", "format_version").
inline constexpr std::string_view kPlanFormat = "pbd.plan";
inline constexpr int kPlanFormatVersion = 1;

struct PlanJsonOptions {
  /// Points per trajectory in the document, >= 2: a longer trajectory is
  /// thinned to this many points evenly spread in time, always keeping the
  /// first and the last, plus every waypoint (a point where the trajectory
  /// is at rest: all velocities 0). The kept points keep their exact
  /// positions, velocities and times; between two waypoints the planned
  /// motion is a straight line in joint space, so the path through the kept
  /// waypoints is exactly the certified one and only the timing between them
  /// is coarser. 0: every point.
  int max_points = 20;
  /// Decimal digits of positions and velocities (rad, rad/s).
  int digits = 5;
};

/// Everything one plan request produced.
struct PlanRecord {
  std::string plan_id;
  const api::TaskModel* task = nullptr;  ///< the model planned (id, version, name, actions)
  const MatchResult* match = nullptr;    ///< the binding
  const TaskPlan* plan = nullptr;
  const ExecutionResult* execution = nullptr;               ///< nullptr when not executed
  Eigen::Isometry3d table = Eigen::Isometry3d::Identity();  ///< table frame in the root frame
  Eigen::VectorXd start;       ///< full robot state the plan starts from
  double planning_time_s = 0;  ///< wall time of plan_task()
  std::string scene_source;    ///< "request" or "current (revision N)"
};

/// The plan document of `record` (every pointer but `execution` must be
/// set). `model` gives the joint names of the start state. See
/// api/schemas/plan.schema.json for the shape; "fallbacks" lists, one
/// sentence each, every attribute any action dropped and every action whose
/// sub-skills were not planned as guarded moves.
[[nodiscard]] nlohmann::json plan_to_json(const PlanRecord& record, const RobotModel& model,
                                          const PlanJsonOptions& options = {});

/// The "fallbacks" sentences of a plan, for printing: "action 1 (pour,
/// right hand): dropped hand: the right hand holds the cup", "action 1
/// (release, right hand): the peg's sub-skills (...) could not be planned as
/// guarded moves: ...".
[[nodiscard]] std::vector<std::string> fallback_sentences(const api::TaskModel& task,
                                                          const TaskPlan& plan);

}  // namespace pbd::planning
