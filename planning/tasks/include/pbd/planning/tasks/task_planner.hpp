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
// The behaviour level: the sub-skills of the task model's behaviour that
// refine a release (SubSkill::action_index, filled by
// learning::attach_behaviour) are how the object is put down. At the model's
// place the release's place motion becomes a transport to where the
// sub-skills start and one guarded Cartesian move per sub-skill
// (plan_guarded_move), for the arm that holds the object; when that cannot be
// planned the object is placed as without them and the report says why.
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
#include "pbd/planning/motion/guarded_move.hpp"
#include "pbd/planning/motion/planner.hpp"
#include "pbd/planning/tasks/fallback.hpp"

namespace pbd::planning {

/// Scene object bound to each object model of the task (ObjectModel::id ->
/// Scene object name): what matching the models in the new scene found.
using ObjectBinding = std::map<std::string, std::string>;

enum class MotionKind {
  kApproach,
  kGrasp,
  kLift,
  kTransport,
  kPlace,
  kRelease,
  kRetreat,
  kPour,
  kHandOver,
  kGuardedMove,  ///< one sub-skill of the behaviour level, a Cartesian segment
                 ///< (TaskMotion::guarded)
};
/// "approach", "grasp", "lift", "transport", "place", "release", "retreat", "pour", "hand_over",
/// "guarded_move".
[[nodiscard]] std::string_view to_string(MotionKind k) noexcept;

/// The sub-skill a kGuardedMove motion performs.
struct GuardedMotion {
  int sub_skill = -1;  ///< index into TaskModel::behaviour->sub_skills
  api::SubSkillKind kind = api::SubSkillKind::kMakeContactTranslation;
  /// The move (api::guarded_moves() of the sub-skill): direction in the table
  /// frame; axis_point moved with the placement (table frame, m); max_travel
  /// the guard's limit (m or rad).
  api::GuardedMove move;
  /// Travel the trajectory goes, m or rad: the demonstrated one
  /// (SubSkill::distance; max_travel when none was recorded), so that the
  /// chain ends where the demonstration's did. The guard may stop it
  /// earlier; an executor that has not felt the guard's condition by its end
  /// may go on along the same line up to move.max_travel.
  double travel = 0;
};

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
  std::optional<api::Hand> receiver;     ///< hand-over: the hand that holds the object afterwards
  std::optional<GuardedMotion> guarded;  ///< set for kGuardedMove only
};

/// What became of one hand action.
struct ActionReport {
  int action = -1;
  api::ActionSymbol symbol = api::ActionSymbol::kPowerGrasp;
  bool done = false;
  std::vector<DroppedAttribute> dropped;
  std::string explanation;  ///< for a person: what was done, what was dropped and why, or why not
  /// Why the sub-skills that refine this action were not planned as guarded
  /// moves (the place was then planned as without them), one sentence;
  /// nullopt when they were, or when none refines it.
  std::optional<std::string> behaviour_fallback;
};

struct TaskPlan {
  std::vector<TaskMotion> motions;    ///< in execution order
  std::vector<ActionReport> actions;  ///< one per action of the task model
  bool complete = false;              ///< every action done
  Eigen::VectorXd final_state;        ///< robot state after the last motion
};

/// Where a release may put the object when the place the model gives cannot
/// be reached (the Position fallback), table frame. The numbers came with
/// the fallbacks themselves and are not tuned: b5ea28f (the first task
/// planner: the rings about the place), 3d09a90 (the place moved from where
/// the object was taken here), 3b43541 (the wording of putting it back).
struct PlaceFallbackOptions {
  /// m: radii of the rings of spots about the model's place, tried after the
  /// place itself, nearest ring first (docs/planning.md: "free spots 6 and
  /// 12 cm around it").
  std::vector<double> rings = {0.06, 0.12};
  /// Spots on each ring, evenly spread from table +x, counter-clockwise.
  int ring_spots = 8;
  /// m: the radius of the ring about the place moved from where the object
  /// was taken in this scene by the demonstration's offset (a release
  /// without a reference object), tried before the rings about the model's
  /// place.
  double taken_ring = 0.06;
  /// m: that moved place (and its ring) is tried only when it is farther
  /// than this from the model's place; nearer, the rings about the place
  /// cover it.
  double moved_apart = 0.03;
  /// m: a demonstration offset shorter than this is reported as putting the
  /// object back where it was taken (the explanation's wording only).
  double put_back = 0.005;
};

/// How a pour brings the container over its target (root frame). From
/// b5ea28f (the first pour: the clearance) and 3d09a90 (the turns, and a
/// target the other hand holds); not tuned.
struct PourOptions {
  /// m between the container's bottom and the target's top while it is
  /// upright over the target.
  double clearance = 0.06;
  /// rad: turns about the vertical axis (root z, through the container's
  /// centre) the hand may come round the container at, tried in order:
  /// 45-degree steps written to three decimals (the last one 3.142, a
  /// little over 180 degrees). Turning a round container about its axis
  /// changes nothing but the arm's posture.
  std::vector<double> container_yaws = {0.0, 0.785, -0.785, 1.571, -1.571, 2.356, -2.356, 3.142};
  /// m: where the other hand brings a target it holds when the pour cannot
  /// reach it where it is held, tried in order: offsets in the root frame
  /// from the origin of plan_task()'s `table` frame, over the table's
  /// middle and towards the robot, where both arms reach.
  std::vector<Eigen::Vector3d> meeting_points = {
      Eigen::Vector3d(-0.15, 0, 0.10), Eigen::Vector3d(-0.20, 0, 0.05),
      Eigen::Vector3d(-0.10, 0, 0.15), Eigen::Vector3d(-0.25, 0, 0.10)};
  /// rad: turns about the vertical axis (root z, through the target's
  /// centre) the holding arm may give the target at a meeting point, tried
  /// in order (as container_yaws).
  std::vector<double> target_yaws = {0.0, 0.785, -0.785, 1.571, -1.571, 2.356, -2.356, 3.142};
};

/// Where and how both hands meet for a hand-over (root frame). From b5ea28f
/// (the first hand-over); not tuned.
struct HandOverOptions {
  /// m: meeting points tried in order, as offsets in the root frame from the
  /// origin of plan_task()'s `table` frame: above the table, towards the
  /// robot.
  std::vector<Eigen::Vector3d> meeting_points = {Eigen::Vector3d(-0.13, 0, 0.30),
                                                 Eigen::Vector3d(-0.18, 0, 0.40),
                                                 Eigen::Vector3d(-0.08, 0, 0.25)};
  /// m: each tool stands this far from the meeting point along root y (the
  /// right one on -y, palms facing), or the object's bounding radius plus
  /// gap_margin when that is more.
  double min_gap = 0.08;
  double gap_margin = 0.05;  ///< m, see min_gap
  /// s: the budget of both arms' collision-free IK at one meeting point.
  double ik_time = 0.5;
};

struct TaskPlannerOptions {
  GraspActionOptions grasp;        ///< grasp fallbacks and the per-motion planner options
  double lift = 0.10;              ///< m the hand rises after a grasp and before a place
  double retreat = 0.10;           ///< m the hand backs off after a release
  double pour_tilt = 1.75;         ///< rad the container is tilted (100 degrees)
  double place_clearance = 0.002;  ///< m between a placed object and the table
  PlaceFallbackOptions place_fallback;
  PourOptions pour;
  HandOverOptions hand_over;
  /// Steps, IK and timing of the guarded moves; `table` is replaced by
  /// plan_task()'s table.
  GuardedMoveOptions guarded;
};

/// Plans every action of `task` in order. A pour or hand-over of an object
/// no hand holds yet grasps it first, with the grasp's fallbacks (hands that
/// hold something are not used); a pour whose grasping hand cannot then
/// pour drops Hand and has the other arm take and pour (when Hand's
/// priority is below the action symbol's). A pour into an object the other
/// hand holds pours over it where that hand holds it. A release without a
/// reference object that cannot be done at the demonstrated place tries,
/// with Position dropped, the place where the object was taken in this
/// scene moved by the same offset as the demonstration moved it. An action that cannot be planned
/// is reported and skipped (with the actions that depend on it: the release
/// of an object never grasped).
///
/// A release refined by sub-skills (task.behaviour, action_index == the
/// release) is tried first at the model's place as: transport to the start
/// of the sub-skills, then one kGuardedMove motion per sub-skill in order,
/// each its demonstrated travel along its direction (table frame). The
/// chain ends with the object at the place's x, y, turned as it is held,
/// its bottom at the height of the contact the last downward (−z)
/// translation reached (SubSkill::axis_point.z; the table when none moves
/// down); it starts that chain's travel back from there, and rotation axes
/// move with the place (by its offset from the demonstrated place,
/// HandAction::position). Every step of the chain is checked against the
/// scene for the robot (the held object may touch: making contact is the
/// point), and the hand, opened at the end, must be free of everything but
/// the object. Failing that, the place is planned as without sub-skills
/// and ActionReport::behaviour_fallback says why; the Position fallback's
/// nearby places are always plain (the sub-skills' contacts belong to the
/// demonstrated place). Sub-skills whose action_index names another kind of
/// action are not planned (only a release puts an object down).
///
/// Throws PlanningError kEmptyTask (no
/// actions), kUnknownObject (an action's object model not in `binding`, or
/// bound to a name not in `scene`), kBadRequest naming
/// "task.behaviour.sub_skills[i]..." for a sub-skill whose direction is not a
/// unit vector or whose action_index is not an action, and what
/// MotionPlanner throws for bad input (a start in collision).
[[nodiscard]] TaskPlan plan_task(MotionPlanner& planner, const RobotModel& model,
                                 const api::TaskModel& task, const Scene& scene,
                                 const ObjectBinding& binding, const Eigen::Isometry3d& table,
                                 const Eigen::VectorXd& start,
                                 const TaskPlannerOptions& options = {});

/// Where a step's object should be relative to its reference, and where it
/// is. For a pour step: the container's centre relative to the target's at
/// the end of the tilt (expected zero: over it).
struct GoalCheck {
  int step = -1;                  ///< index into TaskModel::steps
  std::string object, reference;  ///< scene objects
  Eigen::Vector3d expected =
      Eigen::Vector3d::Zero();  ///< offset from the reference, table frame, m (the model's)
  Eigen::Vector3d actual = Eigen::Vector3d::Zero();  ///< after execution
  double error = 0;                                  ///< horizontal distance between the two, m
  bool ok = false;
};

struct ExecutionResult {
  Scene scene;  ///< the scene after the last motion
  Eigen::VectorXd final_state;
  std::vector<GoalCheck> goals;  ///< one per step with a reference object
  bool goal_reached = false;     ///< every goal check ok
};

/// Replays `plan` kinematically from `start` on `scene`: every trajectory
/// point is applied to the robot model, held objects move with the hand, the
/// scene changes at the motions' ends; then each relation of the task's
/// steps is checked within `tolerance` (m, horizontal).
[[nodiscard]] ExecutionResult execute(const RobotModel& model, const api::TaskModel& task,
                                      const Scene& scene, const ObjectBinding& binding,
                                      const Eigen::Isometry3d& table, const Eigen::VectorXd& start,
                                      const TaskPlan& plan, double tolerance = 0.03);

}  // namespace pbd::planning
