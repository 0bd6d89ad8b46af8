#pragma once

// Forward kinematics of every link, geometric Jacobians and inverse
// kinematics for a 7-DOF arm (damped least squares with Levenberg-Marquardt
// damping, joint limits enforced, the redundancy used to stay away from the
// limits, seeded random restarts).
//
// Frames: every pose is of a link frame in the robot's root frame
// (base_link); state vectors hold every movable joint of the robot, in
// RobotModel's variable order (rad, m).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "pbd/api/result.hpp"
#include "pbd/planning/robot/robot_model.hpp"

namespace pbd::planning {

/// Poses of links in the root frame, one per RobotModel link.
using LinkPoses = std::vector<Eigen::Isometry3d>;

/// Pose of every link for state `q` into `poses` (resized). Does not check `q`.
void forward_kinematics(const RobotModel& model, const Eigen::VectorXd& q, LinkPoses& poses);
/// As above, returning the poses; throws PlanningError kBadState for a bad `q`.
[[nodiscard]] LinkPoses forward_kinematics(const RobotModel& model, const Eigen::VectorXd& q);

/// Lever arms of the movable joints above `link`, for a body whose points
/// lie within `extent` (m) of the link's origin: (variable, lever) for each
/// such joint, by variable, where a step dq of the variable moves no point
/// of the body further than lever * |dq| in any state (for a revolute
/// joint the joint offsets between it and the link plus `extent`; 1 for a
/// prismatic joint). What certified motion checks bound motions by.
[[nodiscard]] std::vector<std::pair<int, double>> joint_levers(const RobotModel& model, int link,
                                                               double extent);

/// Geometric Jacobian of the origin of `link` with respect to the
/// variables of `group` (6 x group size): rows 0-2 linear velocity, rows
/// 3-5 angular velocity, both in the root frame. Columns of joints that do
/// not move `link` are zero. `poses` from forward_kinematics at the same state.
[[nodiscard]] Eigen::Matrix<double, 6, Eigen::Dynamic> jacobian(const RobotModel& model,
                                                                const LinkPoses& poses,
                                                                const Group& group, int link);

/// 6-vector pose error of `current` to reach `target`: position difference
/// (m) then rotation vector (axis * angle, rad), both in the root frame.
[[nodiscard]] Eigen::Matrix<double, 6, 1> pose_error(const Eigen::Isometry3d& target,
                                                     const Eigen::Isometry3d& current);

struct IkOptions {
  double position_tolerance = 1e-4;     ///< m
  double orientation_tolerance = 1e-3;  ///< rad
  int max_iterations = 100;             ///< per attempt
  int max_attempts = 40;                ///< the seed first, then random restarts within the limits
  std::uint64_t seed = 1;               ///< of the restarts
  /// Share of the way to the middle of the joint ranges that one null-space
  /// step moves the joints, once the pose is reached, without leaving it
  /// (0: no redundancy resolution).
  double limit_avoidance_gain = 0.2;
  /// Give up (kTimeout) at this instant.
  std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max();
  /// A converged solution (full state) is returned only if this accepts it
  /// (e.g. collision-free); otherwise the search restarts. Empty: accept all.
  std::function<bool(const Eigen::VectorXd&)> accept;
};

enum class IkStatus {
  kNoSolution,  ///< no attempt converged (the pose is likely out of reach)
  kRejected,    ///< solutions were found but `accept` refused all of them
  kTimeout,     ///< the deadline passed first
};

struct IkFailure {
  IkStatus status = IkStatus::kNoSolution;
  std::string message;                ///< one sentence for a person
  double best_position_error = 0;     ///< m, of the closest attempt
  double best_orientation_error = 0;  ///< rad, of the closest attempt
  int attempts = 0;
};

/// Joint state (full, `seed` with the group's variables replaced) that puts
/// the group's tip link at `target` (root frame), within the joint limits.
/// Throws PlanningError for a group that is not one chain or a bad seed.
[[nodiscard]] api::Result<Eigen::VectorXd, IkFailure> solve_ik(const RobotModel& model,
                                                               const Group& group,
                                                               const Eigen::Isometry3d& target,
                                                               const Eigen::VectorXd& seed,
                                                               const IkOptions& options = {});

}  // namespace pbd::planning
