#pragma once

// Priority fallbacks for a grasp (Ogawara et al. §3.2 "Priority", §6.1):
// plan the hand action exactly as the task model says first; when IK,
// collision or planning fails, drop the attribute of lowest priority that
// can be dropped (with Table 1's priorities: Position, then Hand, i.e. try
// the other arm) and plan again; give up only when the next attribute is
// one a grasp cannot do without (the action symbol, the object). The result
// says, for each dropped attribute, why, in words a person can follow.
//
// This plans the grasp actions (power, precision) of a task model, as
// approach and grasp motions; task_planner.hpp plans whole tasks with it.

#include <Eigen/Geometry>
#include <map>
#include <string>
#include <vector>

#include "pbd/api/result.hpp"
#include "pbd/api/task_model.hpp"
#include "pbd/planning/motion/planner.hpp"
#include "pbd/planning/tasks/grasp.hpp"

namespace pbd::planning {

struct GraspActionOptions {
  /// The Position attribute holds when the object is within this of the
  /// action's position (the grasp point of the demonstration), m.
  double position_tolerance = 0.05;
  PlannerOptions planner;  ///< for each motion; its time_budget bounds each motion
  GraspOptions grasp;
  /// Hands that hold an object (the scene object's name) and so cannot
  /// grasp: a grasp by such a hand fails with that as the reason (and, with
  /// Hand dropped, the other hand is tried).
  std::map<api::Hand, std::string> holding;
};

/// An attribute that was dropped, and why.
struct DroppedAttribute {
  api::AttributeKind attribute = api::AttributeKind::kPosition;
  std::string reason;  ///< e.g. "the right hand cannot reach the cup: ..."
};

struct GraspActionPlan {
  api::Hand hand = api::Hand::kRight;  ///< the hand that grasps
  GraspCandidate grasp;                ///< the grasp used (pose in the object frame)
  Plan approach;                       ///< from the start to the pre-grasp pose (arm group)
  Plan grasp_motion;  ///< from the pre-grasp to the grasp pose, touching the object allowed
  Eigen::VectorXd closed_state;  ///< full state at the grasp with the fingers closed
  std::vector<DroppedAttribute> dropped;
  /// Sentences: what was tried and what came of it, in order.
  std::vector<std::string> log;
};

struct GraspActionFailure {
  std::string reason;  ///< why the action was given up
  std::vector<DroppedAttribute> dropped;
  std::vector<std::string> log;
};

using GraspActionResult = api::Result<GraspActionPlan, GraspActionFailure>;

/// Plans grasp action `action` on scene object `object` (the object bound to
/// the action's object model by the caller's matching). `table` is the table
/// frame (the frame of action positions) in the robot's root frame; `start`
/// the full robot state. Throws PlanningError: kBadRequest (not a grasp
/// action), kUnknownObject (no such object in the scene), and what
/// MotionPlanner throws for bad input (e.g. a start in collision).
[[nodiscard]] GraspActionResult plan_grasp_action(MotionPlanner& planner, const RobotModel& model,
                                                  const Scene& scene, const api::HandAction& action,
                                                  const std::string& object,
                                                  const Eigen::Isometry3d& table,
                                                  const Eigen::VectorXd& start,
                                                  const GraspActionOptions& options = {});

/// One paragraph for a person: the action, the attributes dropped and why,
/// and the hand used.
[[nodiscard]] std::string explain(const GraspActionPlan& plan, const std::string& object);

}  // namespace pbd::planning
