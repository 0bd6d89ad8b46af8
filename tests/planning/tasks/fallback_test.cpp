#include <gtest/gtest.h>

#include "pbd/planning/error/error.hpp"
#include "pbd/planning/robot/kinematics.hpp"
#include "pbd/planning/tasks/fallback.hpp"
#include "robot_fixture.hpp"
#include "scene_fixture.hpp"

namespace pbd::planning {
namespace {

using api::AttributeKind;
using api::Hand;
using test::robot;

// The table frame of the fixture scene: top centre, axes as the root's.
Eigen::Isometry3d table_frame() { return test::table().pose; }

api::HandAction grasp_at(const Eigen::Vector3d& root_position, api::ActionHand hand) {
  api::HandAction a;
  a.action_symbol.value = api::ActionSymbol::kPrecisionGrasp;
  a.hand.value = hand;
  a.position.value = table_frame().inverse() * root_position;
  a.object_model.value = "cup-model";
  return a;
}

// The fixture's cup, moved to (x, y) on the table.
Scene scene_with_cup_at(double x, double y) {
  Scene s = test::table_scene();
  Eigen::Isometry3d p = s.object("cup").pose;
  p.translation().head<2>() = Eigen::Vector2d(x, y);
  s.move_object("cup", p);
  return s;
}

bool mentions(const std::string& text, const std::string& what) {
  return text.find(what) != std::string::npos;
}

void expect_reaches(const GraspActionPlan& p, const Scene& scene) {
  const Eigen::Isometry3d tool = forward_kinematics(
      robot(), p.grasp_motion.goal_state)[static_cast<std::size_t>(robot().tool_link(p.hand))];
  const Eigen::Isometry3d want = scene.object("cup").pose * p.grasp.tcp_in_object;
  EXPECT_LT((tool.translation() - want.translation()).norm(), 2e-3);
  EXPECT_TRUE(p.approach.path.back().isApprox(p.grasp_motion.path.front(), 1e-9));
}

TEST(GraspFallback, ExactlyAsTheModelSays) {
  MotionPlanner planner(robot());
  const Scene scene = test::table_scene();  // cup at (0.65, -0.15): the right hand's side
  const auto r =
      plan_grasp_action(planner, robot(), scene,
                        grasp_at(scene.object("cup").pose.translation(), api::ActionHand::kRight),
                        "cup", table_frame(), robot().default_state());
  ASSERT_TRUE(r) << r.error().reason;
  EXPECT_EQ(r.value().hand, Hand::kRight);
  EXPECT_TRUE(r.value().dropped.empty());
  EXPECT_EQ(r.value().grasp.type, api::RobotGrasp::kPrecision);
  expect_reaches(r.value(), scene);
  EXPECT_TRUE(mentions(explain(r.value(), "cup"), "exactly as the task model says"));
}

TEST(GraspFallback, DropsPositionWhenTheObjectMoved) {
  MotionPlanner planner(robot());
  const Scene scene = scene_with_cup_at(0.62, -0.32);
  // Demonstrated 17 cm away, where the cup stands in the fixture scene.
  const auto r = plan_grasp_action(planner, robot(), scene,
                                   grasp_at({0.65, -0.15, 0.812}, api::ActionHand::kRight), "cup",
                                   table_frame(), robot().default_state());
  ASSERT_TRUE(r) << r.error().reason;
  ASSERT_EQ(r.value().dropped.size(), 1u);
  EXPECT_EQ(r.value().dropped[0].attribute, AttributeKind::kPosition);
  EXPECT_TRUE(mentions(r.value().dropped[0].reason, "17 cm from where it was grasped"))
      << r.value().dropped[0].reason;
  EXPECT_EQ(r.value().hand, Hand::kRight);
  expect_reaches(r.value(), scene);
}

// Ogawara et al. §6.1: the target out of reach of the demonstrated arm, the
// robot drops Hand and uses the other arm.
TEST(GraspFallback, UsesTheOtherArmWhenOutOfReach) {
  MotionPlanner planner(robot());
  const Scene scene = scene_with_cup_at(0.65, 0.30);  // the left side: out of the right arm's reach
  const auto r =
      plan_grasp_action(planner, robot(), scene,
                        grasp_at(scene.object("cup").pose.translation(), api::ActionHand::kRight),
                        "cup", table_frame(), robot().default_state());
  ASSERT_TRUE(r) << r.error().reason;
  EXPECT_EQ(r.value().hand, Hand::kLeft);
  ASSERT_EQ(r.value().dropped.size(), 2u);
  EXPECT_EQ(r.value().dropped[0].attribute, AttributeKind::kPosition);
  EXPECT_EQ(r.value().dropped[1].attribute, AttributeKind::kHand);
  EXPECT_TRUE(mentions(r.value().dropped[1].reason, "the right hand cannot reach the cup"))
      << r.value().dropped[1].reason;
  expect_reaches(r.value(), scene);
  const std::string text = explain(r.value(), "cup");
  EXPECT_TRUE(mentions(text, "left hand")) << text;
  EXPECT_TRUE(mentions(text, "hand, because the right hand cannot reach the cup")) << text;
}

TEST(GraspFallback, PrioritiesDecideTheOrder) {
  MotionPlanner planner(robot());
  const Scene scene = scene_with_cup_at(0.65, 0.30);
  api::HandAction a = grasp_at(scene.object("cup").pose.translation(), api::ActionHand::kRight);
  a.set_priority(AttributeKind::kHand, 0);  // below Position: Hand goes first
  const auto r =
      plan_grasp_action(planner, robot(), scene, a, "cup", table_frame(), robot().default_state());
  ASSERT_TRUE(r) << r.error().reason;
  ASSERT_EQ(r.value().dropped.size(), 1u);
  EXPECT_EQ(r.value().dropped[0].attribute, AttributeKind::kHand);
  EXPECT_EQ(r.value().hand, Hand::kLeft);
}

TEST(GraspFallback, GivesUpOnlyAfterDroppingWhatItMay) {
  MotionPlanner planner(robot());
  const Scene scene = scene_with_cup_at(1.10, 0.0);  // the far edge: no arm reaches it
  GraspActionOptions o;
  o.planner.time_budget = 0.5;
  const auto r =
      plan_grasp_action(planner, robot(), scene,
                        grasp_at(scene.object("cup").pose.translation(), api::ActionHand::kLeft),
                        "cup", table_frame(), robot().default_state(), o);
  ASSERT_FALSE(r);
  ASSERT_EQ(r.error().dropped.size(), 2u);
  EXPECT_TRUE(mentions(r.error().reason, "gave up grasping the cup")) << r.error().reason;
  EXPECT_TRUE(mentions(r.error().reason, "right hand cannot reach")) << r.error().reason;
}

TEST(GraspFallback, BadInput) {
  MotionPlanner planner(robot());
  const Scene scene = test::table_scene();
  api::HandAction release = grasp_at({0.65, -0.15, 0.8}, api::ActionHand::kRight);
  release.action_symbol.value = api::ActionSymbol::kRelease;
  EXPECT_THROW((void)plan_grasp_action(planner, robot(), scene, release, "cup", table_frame(),
                                       robot().default_state()),
               PlanningError);
  try {
    (void)plan_grasp_action(planner, robot(), scene,
                            grasp_at({0.65, -0.15, 0.8}, api::ActionHand::kRight), "saucer",
                            table_frame(), robot().default_state());
    ADD_FAILURE() << "no error";
  } catch (const PlanningError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kUnknownObject);
  }
}

}  // namespace
}  // namespace pbd::planning
