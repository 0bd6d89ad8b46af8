#include <gtest/gtest.h>

#include <random>

#include "pbd/planning/error/error.hpp"
#include "pbd/planning/robot/kinematics.hpp"
#include "robot_fixture.hpp"

namespace pbd::planning {
namespace {

using api::Hand;
using test::robot;

Eigen::VectorXd random_state(const RobotModel& m, std::mt19937_64& rng) {
  Eigen::VectorXd q(m.variable_count());
  for (int i = 0; i < q.size(); ++i)
    q[i] = std::uniform_real_distribution<double>(m.lower()[i], m.upper()[i])(rng);
  return q;
}

TEST(Kinematics, ZeroStateIsTheStretchedArm) {
  const RobotModel& m = robot();
  const Eigen::VectorXd q =
      Eigen::VectorXd::Zero(m.variable_count()).cwiseMax(m.lower()).cwiseMin(m.upper());
  const LinkPoses p = forward_kinematics(m, q);
  // Arm bases at 1.2 m, 0.18 m either side; the stretched arm points out
  // sideways: 0.317 + 0.45 + 0.48 + 0.07 to the flange, 0.12 more to the tcp.
  const double reach = 0.18 + 0.317 + 0.45 + 0.48 + 0.07;
  EXPECT_TRUE(p[static_cast<std::size_t>(m.link_index("left_flange"))].translation().isApprox(
      Eigen::Vector3d(0, reach, 1.2), 1e-9));
  EXPECT_TRUE(p[static_cast<std::size_t>(m.link_index("right_flange"))].translation().isApprox(
      Eigen::Vector3d(0, -reach, 1.2), 1e-9));
  EXPECT_TRUE(p[static_cast<std::size_t>(m.tool_link(Hand::kLeft))].translation().isApprox(
      Eigen::Vector3d(0, reach + 0.12, 1.2), 1e-9));
}

TEST(Kinematics, HomePutsTheHandsOverTheTable) {
  const RobotModel& m = robot();
  const LinkPoses p = forward_kinematics(m, m.default_state());
  for (const Hand h : {Hand::kLeft, Hand::kRight}) {
    const Eigen::Isometry3d& t = p[static_cast<std::size_t>(m.tool_link(h))];
    EXPECT_NEAR(t.translation().x(), 0.55, 0.01);
    EXPECT_NEAR(t.translation().y(), h == Hand::kLeft ? 0.30 : -0.30, 0.01);
    EXPECT_NEAR(t.translation().z(), 1.0, 0.01);
    EXPECT_LT(t.linear().col(2).z(), -0.99);  // pointing down
  }
}

// The analytic Jacobian against central differences of forward kinematics.
TEST(Kinematics, JacobianMatchesFiniteDifferences) {
  const RobotModel& m = robot();
  std::mt19937_64 rng(7);
  for (const char* group : {"left_arm", "right_arm", "both_arms"}) {
    const Group& g = m.group(group);
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::VectorXd q = random_state(m, rng);
      for (const char* link : {"left_tcp", "right_tcp", "right_link4"}) {
        const int l = m.link_index(link);
        const auto J = jacobian(m, forward_kinematics(m, q), g, l);
        ASSERT_EQ(J.cols(), static_cast<Eigen::Index>(g.variables.size()));
        const double h = 1e-6;
        for (std::size_t c = 0; c < g.variables.size(); ++c) {
          Eigen::VectorXd qp = q, qm = q;
          qp[g.variables[c]] += h;
          qm[g.variables[c]] -= h;
          const Eigen::Isometry3d tp = forward_kinematics(m, qp)[static_cast<std::size_t>(l)];
          const Eigen::Isometry3d tm = forward_kinematics(m, qm)[static_cast<std::size_t>(l)];
          const Eigen::Matrix<double, 6, 1> fd = pose_error(tp, tm) / (2 * h);
          EXPECT_LT((J.col(static_cast<Eigen::Index>(c)) - fd).norm(), 1e-5)
              << group << " " << link << " column " << c;
        }
      }
    }
  }
}

TEST(Kinematics, IkReachesReachablePosesWithinLimits) {
  const RobotModel& m = robot();
  std::mt19937_64 rng(11);
  int solved = 0, total = 0;
  for (const Hand h : {Hand::kLeft, Hand::kRight}) {
    const Group& g = m.arm(h);
    for (int trial = 0; trial < 50; ++trial, ++total) {
      const Eigen::VectorXd q = random_state(m, rng);
      const Eigen::Isometry3d target =
          forward_kinematics(m, q)[static_cast<std::size_t>(g.tip_link)];
      IkOptions o;
      o.seed = static_cast<std::uint64_t>(trial);
      const auto r = solve_ik(m, g, target, m.default_state(), o);
      if (!r) continue;
      ++solved;
      const Eigen::VectorXd& s = r.value();
      EXPECT_TRUE((s.array() >= m.lower().array()).all() && (s.array() <= m.upper().array()).all());
      const auto e =
          pose_error(target, forward_kinematics(m, s)[static_cast<std::size_t>(g.tip_link)]);
      EXPECT_LE(e.head<3>().norm(), o.position_tolerance);
      EXPECT_LE(e.tail<3>().norm(), o.orientation_tolerance);
      // Only the arm's joints change.
      for (int v = 0; v < s.size(); ++v)
        if (std::find(g.variables.begin(), g.variables.end(), v) == g.variables.end()) {
          EXPECT_EQ(s[v], m.default_state()[v]);
        }
    }
  }
  EXPECT_GE(solved, total * 95 / 100) << solved << " of " << total;
}

// Mean over the arm of ((q - mid) / half range)^2: 0 mid range, 1 at a limit.
double limit_score(const RobotModel& m, const Group& g, const Eigen::VectorXd& q) {
  double s = 0;
  for (const int v : g.variables) {
    const double mid = (m.lower()[v] + m.upper()[v]) / 2, half = (m.upper()[v] - m.lower()[v]) / 2;
    s += (q[v] - mid) * (q[v] - mid) / (half * half);
  }
  return s / static_cast<double>(g.variables.size());
}

// The null-space step moves a solution along its self-motion towards mid
// range and keeps the pose: seeded with a solution found without it, the
// solution found with it is as accurate and nearer mid range.
TEST(Kinematics, RedundancyKeepsJointsAwayFromLimits) {
  const RobotModel& m = robot();
  const Group& g = m.arm(Hand::kRight);
  std::mt19937_64 rng(3);
  double with = 0, without = 0;
  int n = 0;
  for (int trial = 0; trial < 30; ++trial) {
    const Eigen::Isometry3d target =
        forward_kinematics(m, random_state(m, rng))[static_cast<std::size_t>(g.tip_link)];
    IkOptions plain;
    plain.limit_avoidance_gain = 0;
    const auto rb = solve_ik(m, g, target, m.default_state(), plain);
    if (!rb) continue;
    const auto ra = solve_ik(m, g, target, rb.value(), IkOptions{});
    ASSERT_TRUE(ra) << ra.error().message;
    const auto e =
        pose_error(target, forward_kinematics(m, ra.value())[static_cast<std::size_t>(g.tip_link)]);
    EXPECT_LE(e.head<3>().norm(), IkOptions{}.position_tolerance);
    EXPECT_LE(limit_score(m, g, ra.value()), limit_score(m, g, rb.value()) + 1e-12);
    with += limit_score(m, g, ra.value());
    without += limit_score(m, g, rb.value());
    ++n;
  }
  ASSERT_GT(n, 20);
  EXPECT_LT(with, 0.95 * without) << "mean limit score with " << with / n << ", without "
                                  << without / n;
}

TEST(Kinematics, IkFailuresAreResults) {
  const RobotModel& m = robot();
  const Group& g = m.arm(Hand::kLeft);
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3, 0, 1);
  IkOptions o;
  o.max_attempts = 5;
  const auto r = solve_ik(m, g, far, m.default_state(), o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().status, IkStatus::kNoSolution);
  EXPECT_GT(r.error().best_position_error, 1.0);

  const Eigen::Isometry3d near =
      forward_kinematics(m, m.default_state())[static_cast<std::size_t>(g.tip_link)];
  o.accept = [](const Eigen::VectorXd&) { return false; };
  const auto rejected = solve_ik(m, g, near, m.default_state(), o);
  ASSERT_FALSE(rejected);
  EXPECT_EQ(rejected.error().status, IkStatus::kRejected);

  IkOptions late;
  late.deadline = std::chrono::steady_clock::now();
  const auto timeout = solve_ik(m, g, far, m.default_state(), late);
  ASSERT_FALSE(timeout);
  EXPECT_EQ(timeout.error().status, IkStatus::kTimeout);

  EXPECT_THROW((void)solve_ik(m, m.group("both_arms"), near, m.default_state()), PlanningError);
  EXPECT_THROW((void)solve_ik(m, g, near, Eigen::VectorXd::Zero(2)), PlanningError);
}

}  // namespace
}  // namespace pbd::planning
