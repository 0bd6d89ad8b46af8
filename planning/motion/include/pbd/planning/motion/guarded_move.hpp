#pragma once

// A sub-skill of the behaviour level (api::GuardedMove: a make-contact or a
// slide, Ogawara et al. §4.6) as a Cartesian segment of an arm's plan: the
// hand, and the object it holds rigidly, translate along the move's
// direction or turn about its axis, in small steps, each solved by IK from
// the step before so that the arm follows the line instead of jumping
// between IK branches. The segment is planned for the move's whole
// max_travel; where along it the guard stops the motion (a new contact, or
// the next contact state) is for execution to sense.

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pbd/api/behaviour_model.hpp"
#include "pbd/api/result.hpp"
#include "pbd/planning/motion/trajectory.hpp"
#include "pbd/planning/robot/kinematics.hpp"
#include "pbd/planning/robot/robot_model.hpp"

namespace pbd::planning {

struct GuardedMoveOptions {
  /// The table frame of the move's direction and axis point in the robot's
  /// root frame.
  Eigen::Isometry3d table = Eigen::Isometry3d::Identity();
  double translation_step_m = 0.005;  ///< Cartesian step of a translation, m (> 0)
  double rotation_step_rad = 0.02;    ///< step of a rotation, rad (> 0)
  /// Largest change of any joint between two steps, rad: more means the IK
  /// jumped to another branch, and the arm would leave the line.
  double max_joint_step_rad = 0.2;
  /// Per step; plan_guarded_move() makes one attempt, from the step before
  /// (restarts would jump to another IK branch), whatever max_attempts says.
  IkOptions ik;
  /// Guarded moves go slowly: a fifth of the limits by default.
  TimingOptions timing = slow_timing();

  static TimingOptions slow_timing() {
    TimingOptions t;
    t.velocity_scale = 0.2;
    t.acceleration_scale = 0.2;
    return t;
  }
};

/// A planned guarded move.
struct GuardedSegment {
  api::GuardedMove move;
  /// The group's joints only, at rest at every step (a guarded move may be
  /// stopped at any of them).
  JointTrajectory trajectory;
  std::vector<Eigen::Isometry3d>
      tool_poses;             ///< pose of the group's tip link at every step, root frame
  Eigen::VectorXd end_state;  ///< full state at the end of the travel
};

/// Why a guarded move could not be planned.
struct GuardedMoveFailure {
  double reached = 0;   ///< travel planned before it failed: m or rad
  std::string message;  ///< one sentence for a person
};

/// Plans `move` for the arm `group` (one chain) from the full state `start`.
/// Throws PlanningError kBadRequest for a direction that is not a unit
/// vector, a max_travel that is not > 0, non-positive steps, or a group that
/// is not one chain, and kBadState for a bad `start`. A step the arm cannot
/// reach, or reaches only by jumping, is a failure result naming how far the
/// move got.
[[nodiscard]] api::Result<GuardedSegment, GuardedMoveFailure> plan_guarded_move(
    const RobotModel& model, const std::string& group, const Eigen::VectorXd& start,
    const api::GuardedMove& move, const GuardedMoveOptions& options = {});

}  // namespace pbd::planning
