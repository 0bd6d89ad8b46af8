#include "pbd/planning/motion/trajectory.hpp"

#include <algorithm>
#include <cmath>

#include "pbd/planning/error/error.hpp"

namespace pbd::planning {
namespace {

[[noreturn]] void bad(const std::string& field, const std::string& value, const std::string& why) {
  throw PlanningError(ErrorKind::kBadRequest, field, value, why);
}

// Trapezoidal profile of the path parameter s from 0 to 1 with peak speed
// at most v and acceleration a (both in 1/s, 1/s^2).
struct Profile {
  double accel = 0, peak = 0, t_acc = 0, t_cruise = 0;
  [[nodiscard]] double duration() const { return 2 * t_acc + t_cruise; }
  // (s, ds/dt, d2s/dt2) at time t in [0, duration].
  [[nodiscard]] Eigen::Vector3d at(double t) const {
    const double T = duration();
    t = std::clamp(t, 0.0, T);
    if (t < t_acc) return {0.5 * accel * t * t, accel * t, accel};
    const double s_acc = 0.5 * accel * t_acc * t_acc;
    if (t <= t_acc + t_cruise) return {s_acc + peak * (t - t_acc), peak, 0};
    const double r = T - t;
    return {1 - 0.5 * accel * r * r, accel * r, -accel};
  }
};

Profile profile(double v, double a) {
  Profile p;
  p.accel = a;
  if (v * v / a >= 1) {  // never reaches v: a triangle
    p.t_acc = std::sqrt(1 / a);
    p.peak = a * p.t_acc;
    p.t_cruise = 0;
  } else {
    p.t_acc = v / a;
    p.peak = v;
    p.t_cruise = (1 - v * v / a) / v;
  }
  return p;
}

}  // namespace

JointTrajectory time_parameterise(const std::vector<std::string>& joint_names,
                                  const std::vector<Eigen::VectorXd>& waypoints,
                                  const Eigen::VectorXd& max_velocity,
                                  const Eigen::VectorXd& max_acceleration, const TimingOptions& o) {
  const auto n = static_cast<Eigen::Index>(joint_names.size());
  if (max_velocity.size() != n || max_acceleration.size() != n)
    bad("timing.limits", std::to_string(max_velocity.size()),
        "one velocity and one acceleration limit per joint");
  for (Eigen::Index j = 0; j < n; ++j)
    if (!(max_velocity[j] > 0) || !(max_acceleration[j] > 0) || !std::isfinite(max_velocity[j]) ||
        !std::isfinite(max_acceleration[j]))
      bad("timing.limits[" + joint_names[static_cast<std::size_t>(j)] + "]",
          std::to_string(max_velocity[j]), "limits must be positive and finite");
  if (!(o.velocity_scale > 0 && o.velocity_scale <= 1))
    bad("timing.velocity_scale", std::to_string(o.velocity_scale), "must be in (0, 1]");
  if (!(o.acceleration_scale > 0 && o.acceleration_scale <= 1))
    bad("timing.acceleration_scale", std::to_string(o.acceleration_scale), "must be in (0, 1]");
  if (!(o.sample_period > 0))
    bad("timing.sample_period", std::to_string(o.sample_period), "must be positive");
  if (waypoints.empty()) bad("timing.waypoints", "0", "a trajectory needs at least one waypoint");
  for (std::size_t i = 0; i < waypoints.size(); ++i)
    if (waypoints[i].size() != n || !waypoints[i].allFinite())
      bad("timing.waypoints[" + std::to_string(i) + "]",
          std::to_string(waypoints[i].size()) + " values", "needs one finite value per joint");

  const Eigen::VectorXd vmax = max_velocity * o.velocity_scale;
  const Eigen::VectorXd amax = max_acceleration * o.acceleration_scale;
  JointTrajectory traj;
  traj.joint_names = joint_names;
  // Along q = w_k + s d the joint limits bound ds/dt and d2s/dt2; a segment
  // of no length has no profile (accel 0) and no points.
  std::vector<Profile> profiles(waypoints.size());
  std::vector<int> samples(waypoints.size(), 0);  // points inside segment k
  Eigen::Index points = 1;
  Eigen::VectorXd d(n);
  for (std::size_t k = 0; k + 1 < waypoints.size(); ++k) {
    d = waypoints[k + 1] - waypoints[k];
    if (d.cwiseAbs().maxCoeff() <= 0) continue;
    double v = INFINITY, a = INFINITY;
    for (Eigen::Index j = 0; j < n; ++j) {
      if (d[j] == 0) continue;
      v = std::min(v, vmax[j] / std::abs(d[j]));
      a = std::min(a, amax[j] / std::abs(d[j]));
    }
    profiles[k] = profile(v, a);
    const double T = profiles[k].duration();
    while ((samples[k] + 1) * o.sample_period < T - 1e-9) ++samples[k];
    points += samples[k] + 1;
  }
  traj.positions.resize(n, points);
  traj.velocities.resize(n, points);
  traj.accelerations.resize(n, points);
  traj.time_from_start.resize(static_cast<std::size_t>(points));
  Eigen::Index c = 0;  // the next point
  auto put = [&](double t, const Eigen::VectorXd& q, const Eigen::VectorXd& d,
                 const Eigen::Vector3d& s) {
    traj.positions.col(c) = q + s[0] * d;
    traj.velocities.col(c) = s[1] * d;
    traj.accelerations.col(c) = s[2] * d;
    traj.time_from_start[static_cast<std::size_t>(c++)] = t;
  };
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  const Eigen::Vector3d at_rest = Eigen::Vector3d::Zero();
  put(0, waypoints.front(), zero, at_rest);
  double t0 = 0;
  for (std::size_t k = 0; k + 1 < waypoints.size(); ++k) {
    const Profile& p = profiles[k];
    if (!(p.accel > 0)) continue;  // a segment of no length
    d = waypoints[k + 1] - waypoints[k];
    for (int i = 1; i <= samples[k]; ++i)
      put(t0 + i * o.sample_period, waypoints[k], d, p.at(i * o.sample_period));
    t0 += p.duration();
    put(t0, waypoints[k + 1], zero, at_rest);
  }
  return traj;
}

Eigen::VectorXd positions_at(const JointTrajectory& traj, double t) {
  if (traj.empty()) return {};
  const auto& ts = traj.time_from_start;
  if (t <= ts.front()) return traj.positions.col(0);
  if (t >= ts.back()) return traj.positions.col(static_cast<Eigen::Index>(ts.size()) - 1);
  const auto b = static_cast<Eigen::Index>(std::upper_bound(ts.begin(), ts.end(), t) - ts.begin()),
             a = b - 1;
  const double h = ts[static_cast<std::size_t>(b)] - ts[static_cast<std::size_t>(a)];
  const double s = (t - ts[static_cast<std::size_t>(a)]) / h;
  const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s,
               h01 = -2 * s * s * s + 3 * s * s, h11 = s * s * s - s * s;
  return h00 * traj.positions.col(a) + h10 * h * traj.velocities.col(a) +
         h01 * traj.positions.col(b) + h11 * h * traj.velocities.col(b);
}

}  // namespace pbd::planning
