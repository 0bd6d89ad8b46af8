#include <gtest/gtest.h>

#include "pbd/planning/error.hpp"
#include "pbd/planning/kinematics.hpp"
#include "pbd/planning/task_planner.hpp"
#include "robot_fixture.hpp"
#include "scene_fixture.hpp"

namespace pbd::planning {
namespace {

using api::ActionHand;
using api::ActionSymbol;
using api::Hand;
using test::robot;

Eigen::Isometry3d table_frame() { return test::table().pose; }
Eigen::Vector3d in_table(const Eigen::Vector3d& root) { return table_frame().inverse() * root; }

api::HandAction action(ActionSymbol s, ActionHand h, const Eigen::Vector3d& root_position, const std::string& object) {
  api::HandAction a;
  a.action_symbol.value = s;
  a.hand.value = h;
  a.position.value = in_table(root_position);
  a.object_model.value = object;
  return a;
}

Eigen::Isometry3d on_table(double x, double y, double h) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Eigen::Vector3d(x, y, 0.75 + 0.002 + h / 2);
  return p;
}

// The fixture scene with the cup at (x, y) and a plate at (px, py).
Scene scene(double x, double y, double px, double py) {
  Scene s = test::table_scene();
  s.move_object("cup", on_table(x, y, 0.12));
  s.add_object({"plate", Shape::cylinder(0.10, 0.02), on_table(px, py, 0.02)});
  return s;
}

// "Move cup with precision grasp, behind plate": 16 cm further from the
// robot than the plate, as demonstrated.
api::TaskModel move_behind_plate(ActionHand hand) {
  api::TaskModel t;
  t.id = "move-cup";
  t.actions.push_back(action(ActionSymbol::kPrecisionGrasp, hand, {0.65, -0.15, 0.812}, "cup-m"));
  t.actions.push_back(action(ActionSymbol::kRelease, hand, {0.74, -0.30, 0.812}, "cup-m"));
  api::TaskStep step;
  step.kind = api::StepKind::kMove;
  step.object = "cup-m";
  step.relation.kind = api::RelationKind::kBehind;
  step.relation.reference = "plate-m";
  step.relation.offset_m = Eigen::Vector3d(0.16, 0, 0);
  step.actions = {0, 1};
  t.steps.push_back(step);
  return t;
}

const ObjectBinding kBinding{{"cup-m", "cup"}, {"plate-m", "plate"}, {"bowl-m", "bowl"}};

std::vector<MotionKind> kinds(const TaskPlan& p) {
  std::vector<MotionKind> k;
  for (const auto& m : p.motions) k.push_back(m.kind);
  return k;
}

TEST(TaskPlanner, MovesACupBehindThePlate) {
  MotionPlanner planner(robot());
  const Scene s = scene(0.65, -0.15, 0.60, -0.32);
  const api::TaskModel task = move_behind_plate(ActionHand::kRight);
  const TaskPlan p = plan_task(planner, robot(), task, s, kBinding, table_frame(), robot().default_state());
  for (const auto& a : p.actions) EXPECT_TRUE(a.done) << a.explanation;
  ASSERT_TRUE(p.complete);
  EXPECT_EQ(kinds(p), (std::vector<MotionKind>{MotionKind::kApproach, MotionKind::kGrasp, MotionKind::kLift, MotionKind::kTransport,
                                                MotionKind::kPlace, MotionKind::kRelease, MotionKind::kRetreat}));
  EXPECT_TRUE(p.actions[0].dropped.empty()) << p.actions[0].explanation;
  for (const auto& m : p.motions) EXPECT_EQ(m.hand, Hand::kRight);
  // Replayed, the cup ends up behind the plate as the model says.
  const ExecutionResult e = execute(robot(), task, s, kBinding, table_frame(), robot().default_state(), p);
  ASSERT_EQ(e.goals.size(), 1u);
  EXPECT_TRUE(e.goal_reached) << "error " << e.goals[0].error << " m";
  EXPECT_LT(e.goals[0].error, 0.01);
  EXPECT_FALSE(e.scene.attached_object("cup"));
  EXPECT_TRUE(e.final_state.isApprox(p.final_state, 1e-9));
  // The plate did not move; the cup rests on the table.
  EXPECT_TRUE(e.scene.object("plate").pose.isApprox(s.object("plate").pose));
  EXPECT_NEAR(e.scene.object("cup").pose.translation().z(), 0.75 + 0.002 + 0.06, 2e-3);
}

TEST(TaskPlanner, TheOtherArmWhenTheCupIsOutOfReach) {
  MotionPlanner planner(robot());
  // The cup and the plate on the robot's left: the demonstrated right hand
  // reaches neither.
  const Scene s = scene(0.55, 0.12, 0.60, 0.28);
  const api::TaskModel task = move_behind_plate(ActionHand::kRight);
  const TaskPlan p = plan_task(planner, robot(), task, s, kBinding, table_frame(), robot().default_state());
  ASSERT_TRUE(p.complete) << p.actions[0].explanation << " / " << (p.actions.size() > 1 ? p.actions[1].explanation : "");
  for (const auto& m : p.motions) EXPECT_EQ(m.hand, Hand::kLeft);
  ASSERT_EQ(p.actions[0].dropped.size(), 2u);
  EXPECT_EQ(p.actions[0].dropped[1].attribute, api::AttributeKind::kHand);
  EXPECT_NE(p.actions[0].explanation.find("right hand cannot reach the cup"), std::string::npos) << p.actions[0].explanation;
  ASSERT_EQ(p.actions[1].dropped.size(), 1u);
  EXPECT_NE(p.actions[1].explanation.find("the left hand holds the cup since its grasp"), std::string::npos) << p.actions[1].explanation;
  const ExecutionResult e = execute(robot(), task, s, kBinding, table_frame(), robot().default_state(), p);
  EXPECT_TRUE(e.goal_reached) << "error " << e.goals.front().error << " m";
}

TEST(TaskPlanner, PutsTheCupNearbyWhenItsPlaceIsTaken) {
  MotionPlanner planner(robot());
  Scene s = scene(0.65, -0.15, 0.60, -0.32);
  // A box stands where the model puts the cup (16 cm behind the plate).
  Eigen::Isometry3d taken = Eigen::Isometry3d::Identity();
  taken.translation() = Eigen::Vector3d(0.76, -0.32, 0.75 + 0.002 + 0.05);
  s.add_object({"taken", Shape::box(0.05, 0.05, 0.10), taken});
  const api::TaskModel task = move_behind_plate(ActionHand::kRight);
  const TaskPlan p = plan_task(planner, robot(), task, s, kBinding, table_frame(), robot().default_state());
  ASSERT_TRUE(p.complete) << p.actions[1].explanation;
  ASSERT_EQ(p.actions[1].dropped.size(), 1u);
  EXPECT_EQ(p.actions[1].dropped[0].attribute, api::AttributeKind::kPosition);
  EXPECT_NE(p.actions[1].dropped[0].reason.find("could not be put behind the plate"), std::string::npos) << p.actions[1].dropped[0].reason;
  // Replayed, the cup stands beside its place, so the relation is not met.
  const ExecutionResult e = execute(robot(), task, s, kBinding, table_frame(), robot().default_state(), p);
  ASSERT_EQ(e.goals.size(), 1u);
  EXPECT_FALSE(e.goal_reached);
  EXPECT_GT(e.goals[0].error, 0.05);
  EXPECT_LT(e.goals[0].error, 0.13);
}

TEST(TaskPlanner, HandOverThenPutDown) {
  MotionPlanner planner(robot());
  const Scene s = scene(0.62, -0.25, 0.60, -0.45);
  api::TaskModel task;
  task.id = "hand-over";
  task.actions.push_back(action(ActionSymbol::kPrecisionGrasp, ActionHand::kRight, {0.62, -0.25, 0.812}, "cup-m"));
  task.actions.push_back(action(ActionSymbol::kHandOver, ActionHand::kRight, {0.62, 0.0, 1.05}, "cup-m"));
  task.actions.push_back(action(ActionSymbol::kRelease, ActionHand::kLeft, {0.62, 0.30, 0.812}, "cup-m"));
  const TaskPlan p = plan_task(planner, robot(), task, s, kBinding, table_frame(), robot().default_state());
  for (const auto& a : p.actions) EXPECT_TRUE(a.done) << a.explanation;
  ASSERT_TRUE(p.complete);
  const auto k = kinds(p);
  EXPECT_NE(std::find(k.begin(), k.end(), MotionKind::kHandOver), k.end());
  EXPECT_EQ(p.motions.back().hand, Hand::kLeft);
  const ExecutionResult e = execute(robot(), task, s, kBinding, table_frame(), robot().default_state(), p);
  // No relation in this task: the cup is where the release put it.
  EXPECT_LT((e.scene.object("cup").pose.translation().head<2>() - Eigen::Vector2d(0.62, 0.30)).norm(), 0.01);
}

TEST(TaskPlanner, PoursIntoTheBowl) {
  MotionPlanner planner(robot());
  Scene s = scene(0.60, -0.20, 0.55, -0.45);
  s.add_object({"bowl", Shape::cylinder(0.07, 0.06), on_table(0.72, -0.30, 0.06)});
  api::TaskModel task;
  task.id = "pour";
  task.actions.push_back(action(ActionSymbol::kPrecisionGrasp, ActionHand::kRight, {0.60, -0.20, 0.812}, "cup-m"));
  api::HandAction pour = action(ActionSymbol::kPour, ActionHand::kRight, {0.72, -0.30, 1.0}, "cup-m");
  pour.target_object = "bowl-m";
  task.actions.push_back(pour);
  const TaskPlan p = plan_task(planner, robot(), task, s, kBinding, table_frame(), robot().default_state());
  for (const auto& a : p.actions) EXPECT_TRUE(a.done) << a.explanation;
  ASSERT_TRUE(p.complete);
  // The tilt: at the end of the first pour motion the cup's axis is tipped
  // past horizontal, over the bowl.
  const auto it = std::find_if(p.motions.begin(), p.motions.end(), [](const TaskMotion& m) { return m.kind == MotionKind::kPour; });
  ASSERT_NE(it, p.motions.end());
  Scene held = s;
  Eigen::VectorXd q = robot().default_state();
  for (auto m = p.motions.begin(); m != it; ++m) {
    if (m->plan) q = m->plan->goal_state;
    apply_fingers(m->fingers, q);
    if (m->attach) held.attach("cup", robot().tool_link(Hand::kRight), forward_kinematics(robot(), q)[static_cast<std::size_t>(robot().tool_link(Hand::kRight))], robot().hand_links(Hand::kRight));
  }
  const Eigen::Isometry3d tool = forward_kinematics(robot(), it->plan->goal_state)[static_cast<std::size_t>(robot().tool_link(Hand::kRight))];
  const Eigen::Isometry3d cup = tool * held.attached_object("cup")->object.pose;
  EXPECT_LT(cup.linear().col(2).z(), 0.0);  // tipped past horizontal
  EXPECT_LT((cup.translation() - s.object("bowl").pose.translation()).head<2>().norm(), 0.12);
}

TEST(TaskPlanner, BadInput) {
  MotionPlanner planner(robot());
  const Scene s = scene(0.65, -0.15, 0.60, -0.32);
  api::TaskModel empty;
  empty.id = "empty";
  try {
    (void)plan_task(planner, robot(), empty, s, kBinding, table_frame(), robot().default_state());
    ADD_FAILURE() << "no error";
  } catch (const PlanningError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kEmptyTask);
  }
  api::TaskModel task = move_behind_plate(ActionHand::kRight);
  task.actions[0].object_model.value = "saucer-m";
  try {
    (void)plan_task(planner, robot(), task, s, kBinding, table_frame(), robot().default_state());
    ADD_FAILURE() << "no error";
  } catch (const PlanningError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kUnknownObject);
    EXPECT_EQ(e.value(), "saucer-m");
  }
}

}  // namespace
}  // namespace pbd::planning
