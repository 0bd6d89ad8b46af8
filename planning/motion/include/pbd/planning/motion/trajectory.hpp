#pragma once

// Trajectories with the content of ROS 2's trajectory_msgs/msg/JointTrajectory
// (joint names plus points with positions, velocities, accelerations and
// time from start, here one matrix column per point), and the time
// parameterisation that makes one from a collision-checked piecewise-linear
// joint path.
//
// Time parameterisation: each segment of the path is followed on the
// straight line between its waypoints with a synchronised trapezoidal
// profile (a triangle when the segment is too short to reach the cruise
// speed): every joint starts and stops together, the joint that needs the
// most time runs at its velocity or acceleration limit, and the robot stops
// at every waypoint. Stopping is what a piecewise-linear path needs: a
// corner passed at non-zero speed asks for an infinite acceleration; rounding
// the corner instead would leave the path that was checked for collisions.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace pbd::planning {

/// A timed joint trajectory. Its points are columns: point k (ROS 2's
/// points[k]) is positions.col(k), velocities.col(k), accelerations.col(k)
/// and time_from_start[k]; row j is joint_names[j]. Stored as matrices
/// rather than one object per point because a plan has hundreds of points
/// and three small allocations per point were a tenth of a short plan's
/// time; the plan document (plan_json.hpp) writes the ROS 2 shape.
struct JointTrajectory {
  std::string frame_id = "base_link";  ///< as header.frame_id
  std::vector<std::string> joint_names;
  Eigen::MatrixXd positions;            ///< rad or m: joint_names.size() x size()
  Eigen::MatrixXd velocities;           ///< rad/s or m/s: joint_names.size() x size()
  Eigen::MatrixXd accelerations;        ///< rad/s^2 or m/s^2: joint_names.size() x size()
  std::vector<double> time_from_start;  ///< s, one per point, increasing from 0

  /// Number of points.
  [[nodiscard]] std::size_t size() const noexcept { return time_from_start.size(); }
  [[nodiscard]] bool empty() const noexcept { return time_from_start.empty(); }
  /// time_from_start of the last point, s (0 when empty).
  [[nodiscard]] double duration() const noexcept {
    return time_from_start.empty() ? 0 : time_from_start.back();
  }
};

struct TimingOptions {
  double sample_period = 0.01;      ///< s between points (waypoints are always points too)
  double velocity_scale = 1.0;      ///< share of the velocity limits used, (0, 1]
  double acceleration_scale = 1.0;  ///< share of the acceleration limits used, (0, 1]
};

/// A trajectory through `waypoints` (each of joint_names.size() values),
/// at rest at each of them, within `max_velocity` and `max_acceleration`
/// (per joint, scaled by the options). Consecutive equal waypoints are
/// merged. Throws PlanningError kBadRequest for sizes that do not match,
/// non-finite values, non-positive limits or scales outside (0, 1].
[[nodiscard]] JointTrajectory time_parameterise(const std::vector<std::string>& joint_names,
                                                const std::vector<Eigen::VectorXd>& waypoints,
                                                const Eigen::VectorXd& max_velocity,
                                                const Eigen::VectorXd& max_acceleration,
                                                const TimingOptions& options = {});

/// Positions at time `t` (clamped to the trajectory), by cubic Hermite
/// interpolation of the neighbouring points' positions and velocities.
[[nodiscard]] Eigen::VectorXd positions_at(const JointTrajectory& trajectory, double t);

}  // namespace pbd::planning
