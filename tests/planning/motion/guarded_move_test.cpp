// Guarded moves (the behaviour level's sub-skills) as Cartesian segments of
// an arm's plan: the tool follows the line or the turn, a move out of reach
// says how far it got, bad input is named, and the peg-in-hole's analysed
// sub-skills become a chain of segments.

#include "pbd/planning/motion/guarded_move.hpp"

#include <gtest/gtest.h>

#include "assembly_demo.hpp"
#include "pbd/learning/behaviour/behaviour.hpp"
#include "pbd/planning/error/error.hpp"
#include "robot_fixture.hpp"

namespace pbd::planning {
namespace {

using test::robot;

Eigen::Isometry3d tool(const Eigen::VectorXd& q) {
  return forward_kinematics(robot(),
                            q)[static_cast<std::size_t>(robot().group("right_arm").tip_link)];
}

// The full state of a point of a trajectory of the right arm's joints.
Eigen::VectorXd full_state(const JointTrajectory& t, double at) {
  Eigen::VectorXd q = robot().default_state();
  const Eigen::VectorXd arm = positions_at(t, at);
  const auto& vars = robot().group("right_arm").variables;
  for (std::size_t i = 0; i < vars.size(); ++i) q(vars[i]) = arm(static_cast<Eigen::Index>(i));
  return q;
}

TEST(GuardedMove, TranslationKeepsTheToolOnTheLine) {
  const Eigen::VectorXd start = robot().default_state();
  api::GuardedMove m;
  m.direction = -Eigen::Vector3d::UnitZ();
  m.max_travel = 0.05;
  const auto r = plan_guarded_move(robot(), "right_arm", start, m);
  ASSERT_TRUE(r) << r.error().message;
  const auto& seg = r.value();
  EXPECT_EQ(seg.tool_poses.size(), 11u);  // 5 mm steps
  const Eigen::Isometry3d t0 = tool(start), t1 = tool(seg.end_state);
  EXPECT_LT((t1.translation() - (t0.translation() - 0.05 * Eigen::Vector3d::UnitZ())).norm(), 1e-3);
  EXPECT_LT(Eigen::AngleAxisd(t0.linear().transpose() * t1.linear()).angle(), 2e-3);
  // Between the steps too: the executed trajectory stays on the line.
  const double T = seg.trajectory.duration();
  ASSERT_GT(T, 0);
  for (int k = 0; k <= 40; ++k) {
    const Eigen::Vector3d p =
        tool(full_state(seg.trajectory, T * k / 40.0)).translation() - t0.translation();
    const Eigen::Vector3d off_line = p - p.dot(m.direction) * m.direction;
    EXPECT_LT(off_line.norm(), 2e-3) << "at " << k << "/40";
    EXPECT_GE(p.dot(m.direction), -1e-3);
    EXPECT_LE(p.dot(m.direction), 0.05 + 1e-3);
  }
  // Within the joint limits, slowly (the default timing scale).
  const Eigen::MatrixXd& velocities = seg.trajectory.velocities;
  for (Eigen::Index c = 0; c < velocities.cols(); ++c)
    for (Eigen::Index i = 0; i < velocities.rows(); ++i) {
      const int v = robot().group("right_arm").variables[static_cast<std::size_t>(i)];
      EXPECT_LE(std::abs(velocities(i, c)), 0.2 * robot().max_velocity()(v) + 1e-9);
    }
}

TEST(GuardedMove, RotationTurnsTheToolAboutTheAxis) {
  const Eigen::VectorXd start = robot().default_state();
  const Eigen::Isometry3d t0 = tool(start);
  api::GuardedMove m;
  m.rotation = true;
  m.direction = Eigen::Vector3d::UnitZ();
  m.axis_point =
      t0.translation() + Eigen::Vector3d(0.03, 0, 0);  // an axis beside the hand, as an edge is
  m.max_travel = 0.3;
  const auto r = plan_guarded_move(robot(), "right_arm", start, m);
  ASSERT_TRUE(r) << r.error().message;
  const Eigen::Isometry3d want = Eigen::Translation3d(m.axis_point) *
                                 Eigen::AngleAxisd(0.3, m.direction) *
                                 Eigen::Translation3d(-m.axis_point) * t0;
  const Eigen::Isometry3d got = tool(r.value().end_state);
  EXPECT_LT((got.translation() - want.translation()).norm(), 1e-3);
  EXPECT_LT(Eigen::AngleAxisd(want.linear().transpose() * got.linear()).angle(), 2e-3);
  EXPECT_EQ(r.value().tool_poses.size(), 16u);  // 0.02 rad steps
}

TEST(GuardedMove, TheTableFrameTurnsTheDirection) {
  // A table turned by 90 degrees about z: its -x is the root frame's -y.
  const Eigen::VectorXd start = robot().default_state();
  GuardedMoveOptions o;
  o.table.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  api::GuardedMove m;
  m.direction = -Eigen::Vector3d::UnitX();
  m.max_travel = 0.03;
  const auto r = plan_guarded_move(robot(), "right_arm", start, m, o);
  ASSERT_TRUE(r) << r.error().message;
  const Eigen::Vector3d d = tool(r.value().end_state).translation() - tool(start).translation();
  EXPECT_LT((d - Eigen::Vector3d(0, -0.03, 0)).norm(), 1e-3);
}

TEST(GuardedMove, OutOfReachSaysHowFarItGot) {
  api::GuardedMove m;
  m.direction = Eigen::Vector3d::UnitY();
  m.max_travel = 3.0;  // far beyond the arm's reach
  const auto r = plan_guarded_move(robot(), "right_arm", robot().default_state(), m);
  ASSERT_FALSE(r);
  EXPECT_GT(r.error().reached, 0.0);
  EXPECT_LT(r.error().reached, 1.5);
  EXPECT_NE(r.error().message.find("cannot follow"), std::string::npos) << r.error().message;
}

TEST(GuardedMove, BadInputIsNamed) {
  const Eigen::VectorXd start = robot().default_state();
  const auto field_of = [&](const api::GuardedMove& m, const Eigen::VectorXd& q) {
    try {
      (void)plan_guarded_move(robot(), "right_arm", q, m);
    } catch (const PlanningError& e) {
      return e.field();
    }
    return std::string("no error");
  };
  api::GuardedMove m;
  m.max_travel = 0.01;
  m.direction = Eigen::Vector3d(0, 0, 2);
  EXPECT_EQ(field_of(m, start), "move.direction");
  m.direction = Eigen::Vector3d::UnitZ();
  m.max_travel = 0;
  EXPECT_EQ(field_of(m, start), "move.max_travel");
  m.max_travel = 0.01;
  Eigen::VectorXd bad = start;
  bad(0) = std::nan("");
  EXPECT_EQ(field_of(m, bad).rfind("start[", 0), 0u)
      << field_of(m, bad);  // names the joint, e.g. start[head_pan]
  EXPECT_THROW((void)plan_guarded_move(robot(), "no_such_group", start, m), PlanningError);
}

TEST(GuardedMove, PegInHoleSubSkillsBecomeAChainOfSegments) {
  // The behaviour level's analysis of the simulated peg-in-hole, mapped to
  // the right arm's plan: each segment starts where the one before ended.
  const auto analysis = learning::analyse_behaviour(
      ::pbd::test::to_demonstration(sim::record_assembly(sim::AssemblyTask::kPegInHole, {}, 3)));
  const auto moves = learning::guarded_moves(analysis.model);
  ASSERT_EQ(moves.size(), 2u);
  Eigen::VectorXd q = robot().default_state();
  const Eigen::Vector3d p0 = tool(q).translation();
  double down = 0;
  for (const auto& m : moves) {
    EXPECT_FALSE(m.rotation);
    const auto r = plan_guarded_move(robot(), "right_arm", q, m);
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_LT((tool(r.value().end_state).translation() - tool(q).translation() -
               m.max_travel * m.direction)
                  .norm(),
              1e-3);
    down += m.max_travel * -m.direction.z();
    q = r.value().end_state;
  }
  EXPECT_NEAR(p0.z() - tool(q).translation().z(), down, 2e-3);
  EXPECT_GT(down, 0.0);  // into the hole
}

}  // namespace
}  // namespace pbd::planning
