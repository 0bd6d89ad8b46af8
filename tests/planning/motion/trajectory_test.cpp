#include <gtest/gtest.h>

#include <random>

#include "pbd/planning/error/error.hpp"
#include "pbd/planning/motion/trajectory.hpp"
#include "robot_fixture.hpp"

namespace pbd::planning {
namespace {

struct Limits {
  std::vector<std::string> names;
  Eigen::VectorXd v, a;
};

Limits arm_limits() {
  const RobotModel& m = test::robot();
  Limits l;
  const auto& vars = m.group("right_arm").variables;
  l.v.resize(static_cast<Eigen::Index>(vars.size()));
  l.a.resize(l.v.size());
  for (std::size_t i = 0; i < vars.size(); ++i) {
    l.names.push_back(m.variable_joint(vars[i]).name);
    l.v[static_cast<Eigen::Index>(i)] = m.max_velocity()[vars[i]];
    l.a[static_cast<Eigen::Index>(i)] = m.max_acceleration()[vars[i]];
  }
  return l;
}

// Fastest time for one joint alone to move d from rest to rest.
double single_joint_time(double d, double v, double a) {
  d = std::abs(d);
  return d * a >= v * v ? d / v + v / a : 2 * std::sqrt(d / a);
}

TEST(Trajectory, RespectsVelocityAndAccelerationLimits) {
  const Limits l = arm_limits();
  std::mt19937_64 rng(2);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<Eigen::VectorXd> w;
    // Long and short segments: some reach cruise speed, some only a triangle.
    const double scale = trial % 2 ? 2.0 : 0.05;
    for (int k = 0; k < 5; ++k)
      w.push_back(Eigen::VectorXd::NullaryExpr(
          7, [&] { return std::uniform_real_distribution<double>(-scale, scale)(rng); }));
    TimingOptions o;
    o.velocity_scale = trial % 3 ? 1.0 : 0.5;
    const JointTrajectory t = time_parameterise(l.names, w, l.v, l.a, o);
    const Eigen::VectorXd vmax = l.v * o.velocity_scale, amax = l.a;
    ASSERT_EQ(t.joint_names, l.names);
    ASSERT_GE(t.size(), 5u);
    ASSERT_EQ(t.positions.rows(), 7);
    ASSERT_EQ(t.positions.cols(), static_cast<Eigen::Index>(t.size()));
    ASSERT_EQ(t.velocities.cols(), t.positions.cols());
    ASSERT_EQ(t.accelerations.cols(), t.positions.cols());
    std::size_t next_waypoint = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
      const auto c = static_cast<Eigen::Index>(i);
      const Eigen::VectorXd q = t.positions.col(c), v = t.velocities.col(c),
                            a = t.accelerations.col(c);
      EXPECT_TRUE((v.cwiseAbs().array() <= vmax.array() * (1 + 1e-9)).all())
          << "velocity at point " << i;
      EXPECT_TRUE((a.cwiseAbs().array() <= amax.array() * (1 + 1e-9)).all())
          << "acceleration at point " << i;
      if (next_waypoint < w.size() && q.isApprox(w[next_waypoint], 1e-12)) {
        EXPECT_LT(v.norm(), 1e-12) << "at rest at waypoint " << next_waypoint;
        ++next_waypoint;
      }
      if (i == 0) continue;
      const double dt = t.time_from_start[i] - t.time_from_start[i - 1];
      ASSERT_GT(dt, 0);
      // Finite differences stay within the limits too (the profile is exact).
      EXPECT_TRUE(
          ((q - t.positions.col(c - 1)).cwiseAbs().array() <= vmax.array() * dt * (1 + 1e-6)).all())
          << i;
      EXPECT_TRUE(
          ((v - t.velocities.col(c - 1)).cwiseAbs().array() <= amax.array() * dt * (1 + 1e-6))
              .all())
          << i;
    }
    EXPECT_EQ(next_waypoint, w.size()) << "every waypoint is a point of the trajectory";
    // Each segment takes at least as long as its slowest joint alone would,
    // and one joint reaches its limit (the profile is as fast as allowed).
    double lower_bound = 0;
    for (std::size_t k = 0; k + 1 < w.size(); ++k) {
      double seg = 0;
      for (Eigen::Index j = 0; j < 7; ++j)
        seg = std::max(seg, single_joint_time(w[k + 1][j] - w[k][j], vmax[j], amax[j]));
      lower_bound += seg;
    }
    EXPECT_GE(t.duration(), lower_bound * (1 - 1e-9));
    bool saturated = false;
    for (Eigen::Index c = 0; c < t.positions.cols(); ++c)
      for (Eigen::Index j = 0; j < 7; ++j)
        saturated = saturated || std::abs(t.velocities(j, c)) >= vmax[j] * (1 - 1e-9) ||
                    std::abs(t.accelerations(j, c)) >= amax[j] * (1 - 1e-9);
    EXPECT_TRUE(saturated);
  }
}

TEST(Trajectory, OneJointAloneIsTimeOptimal) {
  const Limits l = arm_limits();
  std::vector<Eigen::VectorXd> w{Eigen::VectorXd::Zero(7), Eigen::VectorXd::Zero(7)};
  w[1][0] = 1.5;  // S1: v 1 rad/s, a 2 rad/s^2: 0.5 s up, 1 s cruise, 0.5 s down
  const JointTrajectory t = time_parameterise(l.names, w, l.v, l.a);
  EXPECT_NEAR(t.duration(), single_joint_time(1.5, l.v[0], l.a[0]), 1e-12);
  EXPECT_NEAR(t.duration(), 2.0, 1e-12);
}

TEST(Trajectory, InterpolationPassesThroughPoints) {
  const Limits l = arm_limits();
  std::vector<Eigen::VectorXd> w{Eigen::VectorXd::Zero(7), Eigen::VectorXd::Constant(7, 0.3),
                                 Eigen::VectorXd::Constant(7, -0.2)};
  const JointTrajectory t = time_parameterise(l.names, w, l.v, l.a);
  for (std::size_t i = 0; i < t.size(); ++i)
    EXPECT_TRUE(positions_at(t, t.time_from_start[i])
                    .isApprox(t.positions.col(static_cast<Eigen::Index>(i)), 1e-9));
  EXPECT_TRUE(positions_at(t, -1).isApprox(w.front()));
  EXPECT_TRUE(positions_at(t, 1e9).isApprox(w.back()));
  // Merged duplicates; a single waypoint is a trajectory of one point.
  EXPECT_EQ(time_parameterise(l.names, {w[0], w[0]}, l.v, l.a).size(), 1u);
}

TEST(Trajectory, BadInput) {
  const Limits l = arm_limits();
  const std::vector<Eigen::VectorXd> w{Eigen::VectorXd::Zero(7), Eigen::VectorXd::Ones(7)};
  EXPECT_THROW((void)time_parameterise(l.names, {}, l.v, l.a), PlanningError);
  EXPECT_THROW((void)time_parameterise(l.names, {Eigen::VectorXd::Zero(3)}, l.v, l.a),
               PlanningError);
  EXPECT_THROW((void)time_parameterise(l.names, w, -l.v, l.a), PlanningError);
  EXPECT_THROW((void)time_parameterise(l.names, w, l.v, l.a.head(3)), PlanningError);
  TimingOptions o;
  o.velocity_scale = 1.5;
  EXPECT_THROW((void)time_parameterise(l.names, w, l.v, l.a, o), PlanningError);
  std::vector<Eigen::VectorXd> nan = w;
  nan[1][2] = NAN;
  EXPECT_THROW((void)time_parameterise(l.names, nan, l.v, l.a), PlanningError);
}

}  // namespace
}  // namespace pbd::planning
