#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include <nlohmann/json.hpp>

#include "assembly_demo.hpp"
#include "json_schema.hpp"
#include "pbd/planning/error/error.hpp"
#include "pbd/planning/robot/kinematics.hpp"
#include "pbd/planning/tasks/plan_json.hpp"
#include "pbd/planning/tasks/task_planner.hpp"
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

api::HandAction action(ActionSymbol s, ActionHand h, const Eigen::Vector3d& root_position,
                       const std::string& object) {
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
  const TaskPlan p =
      plan_task(planner, robot(), task, s, kBinding, table_frame(), robot().default_state());
  for (const auto& a : p.actions) EXPECT_TRUE(a.done) << a.explanation;
  ASSERT_TRUE(p.complete);
  EXPECT_EQ(kinds(p),
            (std::vector<MotionKind>{MotionKind::kApproach, MotionKind::kGrasp, MotionKind::kLift,
                                     MotionKind::kTransport, MotionKind::kPlace,
                                     MotionKind::kRelease, MotionKind::kRetreat}));
  EXPECT_TRUE(p.actions[0].dropped.empty()) << p.actions[0].explanation;
  for (const auto& m : p.motions) EXPECT_EQ(m.hand, Hand::kRight);
  // Replayed, the cup ends up behind the plate as the model says.
  const ExecutionResult e =
      execute(robot(), task, s, kBinding, table_frame(), robot().default_state(), p);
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
  const TaskPlan p =
      plan_task(planner, robot(), task, s, kBinding, table_frame(), robot().default_state());
  ASSERT_TRUE(p.complete) << p.actions[0].explanation << " / "
                          << (p.actions.size() > 1 ? p.actions[1].explanation : "");
  for (const auto& m : p.motions) EXPECT_EQ(m.hand, Hand::kLeft);
  ASSERT_EQ(p.actions[0].dropped.size(), 2u);
  EXPECT_EQ(p.actions[0].dropped[1].attribute, api::AttributeKind::kHand);
  EXPECT_NE(p.actions[0].explanation.find("right hand cannot reach the cup"), std::string::npos)
      << p.actions[0].explanation;
  ASSERT_EQ(p.actions[1].dropped.size(), 1u);
  EXPECT_NE(p.actions[1].explanation.find("the left hand holds the cup since its grasp"),
            std::string::npos)
      << p.actions[1].explanation;
  const ExecutionResult e =
      execute(robot(), task, s, kBinding, table_frame(), robot().default_state(), p);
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
  const TaskPlan p =
      plan_task(planner, robot(), task, s, kBinding, table_frame(), robot().default_state());
  ASSERT_TRUE(p.complete) << p.actions[1].explanation;
  ASSERT_EQ(p.actions[1].dropped.size(), 1u);
  EXPECT_EQ(p.actions[1].dropped[0].attribute, api::AttributeKind::kPosition);
  EXPECT_NE(p.actions[1].dropped[0].reason.find("could not be put behind the plate"),
            std::string::npos)
      << p.actions[1].dropped[0].reason;
  // Replayed, the cup stands beside its place, so the relation is not met.
  const ExecutionResult e =
      execute(robot(), task, s, kBinding, table_frame(), robot().default_state(), p);
  ASSERT_EQ(e.goals.size(), 1u);
  EXPECT_FALSE(e.goal_reached);
  EXPECT_GT(e.goals[0].error, 0.05);
  EXPECT_LT(e.goals[0].error, 0.13);
}

// A release without a reference object whose demonstrated place is taken,
// in a rearranged scene: the cup goes where it was taken here, moved by the
// demonstration's offset (10 cm to the left), and the reason says so.
TEST(TaskPlanner, ARearrangedCupIsMovedByTheDemonstratedOffset) {
  MotionPlanner planner(robot());
  Scene s = scene(0.60, -0.32, 0.45, 0.30);
  Eigen::Isometry3d taken = Eigen::Isometry3d::Identity();
  taken.translation() = Eigen::Vector3d(0.65, -0.05, 0.75 + 0.002 + 0.05);
  s.add_object({"taken", Shape::box(0.05, 0.05, 0.10), taken});
  const Eigen::Vector3d grasped{0.65, -0.15, 0.812}, released{0.65, -0.05, 0.812};
  api::TaskModel task;
  task.id = "nudge-cup";
  task.actions.push_back(
      action(ActionSymbol::kPrecisionGrasp, ActionHand::kRight, grasped, "cup-m"));
  task.actions.push_back(action(ActionSymbol::kRelease, ActionHand::kRight, released, "cup-m"));
  const TaskPlan p =
      plan_task(planner, robot(), task, s, kBinding, table_frame(), robot().default_state());
  ASSERT_TRUE(p.complete) << p.actions[1].explanation;
  ASSERT_EQ(p.actions[1].dropped.size(), 1u) << p.actions[1].explanation;
  EXPECT_EQ(p.actions[1].dropped[0].attribute, api::AttributeKind::kPosition);
  EXPECT_NE(p.actions[1].dropped[0].reason.find(
                "where it was taken here, moved 10 cm as in the demonstration"),
            std::string::npos)
      << p.actions[1].dropped[0].reason;
  const ExecutionResult e =
      execute(robot(), task, s, kBinding, table_frame(), robot().default_state(), p);
  const Eigen::Vector3d want =
      in_table(s.object("cup").pose.translation()) + in_table(released) - in_table(grasped);
  const Eigen::Vector3d got = in_table(e.scene.object("cup").pose.translation());
  EXPECT_LT((got - want).head<2>().norm(), 0.01) << got.transpose() << " want " << want.transpose();
}

TEST(TaskPlanner, HandOverThenPutDown) {
  MotionPlanner planner(robot());
  const Scene s = scene(0.62, -0.25, 0.60, -0.45);
  api::TaskModel task;
  task.id = "hand-over";
  task.actions.push_back(
      action(ActionSymbol::kPrecisionGrasp, ActionHand::kRight, {0.62, -0.25, 0.812}, "cup-m"));
  task.actions.push_back(
      action(ActionSymbol::kHandOver, ActionHand::kRight, {0.62, 0.0, 1.05}, "cup-m"));
  task.actions.push_back(
      action(ActionSymbol::kRelease, ActionHand::kLeft, {0.62, 0.30, 0.812}, "cup-m"));
  const TaskPlan p =
      plan_task(planner, robot(), task, s, kBinding, table_frame(), robot().default_state());
  for (const auto& a : p.actions) EXPECT_TRUE(a.done) << a.explanation;
  ASSERT_TRUE(p.complete);
  const auto k = kinds(p);
  EXPECT_NE(std::find(k.begin(), k.end(), MotionKind::kHandOver), k.end());
  EXPECT_EQ(p.motions.back().hand, Hand::kLeft);
  const ExecutionResult e =
      execute(robot(), task, s, kBinding, table_frame(), robot().default_state(), p);
  // No relation in this task: the cup is where the release put it.
  EXPECT_LT(
      (e.scene.object("cup").pose.translation().head<2>() - Eigen::Vector2d(0.62, 0.30)).norm(),
      0.01);
}

TEST(TaskPlanner, PoursIntoTheBowl) {
  MotionPlanner planner(robot());
  Scene s = scene(0.60, -0.20, 0.55, -0.45);
  s.add_object({"bowl", Shape::cylinder(0.07, 0.06), on_table(0.72, -0.30, 0.06)});
  api::TaskModel task;
  task.id = "pour";
  task.actions.push_back(
      action(ActionSymbol::kPrecisionGrasp, ActionHand::kRight, {0.60, -0.20, 0.812}, "cup-m"));
  api::HandAction pour =
      action(ActionSymbol::kPour, ActionHand::kRight, {0.72, -0.30, 1.0}, "cup-m");
  pour.target_object = "bowl-m";
  task.actions.push_back(pour);
  const TaskPlan p =
      plan_task(planner, robot(), task, s, kBinding, table_frame(), robot().default_state());
  for (const auto& a : p.actions) EXPECT_TRUE(a.done) << a.explanation;
  ASSERT_TRUE(p.complete);
  // The tilt: at the end of the first pour motion the cup's axis is tipped
  // past horizontal, over the bowl.
  const auto it = std::find_if(p.motions.begin(), p.motions.end(),
                               [](const TaskMotion& m) { return m.kind == MotionKind::kPour; });
  ASSERT_NE(it, p.motions.end());
  Scene held = s;
  Eigen::VectorXd q = robot().default_state();
  for (auto m = p.motions.begin(); m != it; ++m) {
    if (m->plan) q = m->plan->goal_state;
    apply_fingers(m->fingers, q);
    if (m->attach)
      held.attach(
          "cup", robot().tool_link(Hand::kRight),
          forward_kinematics(robot(), q)[static_cast<std::size_t>(robot().tool_link(Hand::kRight))],
          robot().hand_links(Hand::kRight));
  }
  const Eigen::Isometry3d tool = forward_kinematics(
      robot(), it->plan->goal_state)[static_cast<std::size_t>(robot().tool_link(Hand::kRight))];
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

// The peg-in-hole of Ogawara et al. §6.2: the simulator's demonstration
// (seed 3, tracker noise 0.3 mm / 3 mrad) moved into the task's table frame,
// analysed by the behaviour level and attached to its task model (grasp the
// peg, release it into the hole), planned in a new scene where the hole
// stands elsewhere: the same 3 x 3 x 6 cm peg and the same hole (4 cm deep,
// rim 5 cm above the table, 2 cm walls, a flush fit).
constexpr double kHoleHalf = 0.015, kWall = 0.02, kRim = 0.05;

struct PegScene {
  api::TaskModel task;
  Scene scene;
  ObjectBinding binding{{"peg", "peg"}, {"hole", "hole"}};
};

PegScene peg_scene(double rim = kRim) {
  PegScene p;
  p.task = ::pbd::test::assembly_task(
      ::pbd::test::moved_by(sim::record_assembly(sim::AssemblyTask::kPegInHole, {0.3e-3, 3e-3}, 3),
                            Eigen::Vector3d(-0.3, -0.1, 0)));
  p.scene.set_table(test::table());
  const Eigen::Vector3d hole(0.68, -0.10, 0.75);  // root frame, on the table top
  const auto part = [&](const std::string& name, const Eigen::Vector3d& lo,
                        const Eigen::Vector3d& hi) {
    Eigen::Isometry3d at = Eigen::Isometry3d::Identity();
    at.translation() = hole + (lo + hi) / 2;
    const Eigen::Vector3d size = hi - lo;
    p.scene.add_object({name, Shape::box(size.x(), size.y(), size.z()), at});
  };
  const double w = kHoleHalf, t = kWall;
  part("hole", {-w - t, -w - t, 0},
       {w + t, w + t, 0.01});  // the bottom: what the model's "hole" binds to
  part("hole.wall_px", {w, -w - t, 0.01}, {w + t, w + t, rim});
  part("hole.wall_nx", {-w - t, -w - t, 0.01}, {-w, w + t, rim});
  part("hole.wall_py", {-w, w, 0.01}, {w, w + t, rim});
  part("hole.wall_ny", {-w, -w - t, 0.01}, {w, -w, rim});
  p.scene.add_object({"peg", Shape::box(2 * w, 2 * w, 0.06), on_table(0.60, -0.30, 0.06)});
  return p;
}

struct PlannedPeg {
  PegScene s;
  TaskPlan plan;
  ExecutionResult run;
};

// Planned once for the tests below.
const PlannedPeg& planned_peg() {
  static const PlannedPeg p = [] {
    PlannedPeg out{peg_scene(), {}, {}};
    MotionPlanner planner(robot());
    out.plan = plan_task(planner, robot(), out.s.task, out.s.scene, out.s.binding, table_frame(),
                         robot().default_state());
    out.run = execute(robot(), out.s.task, out.s.scene, out.s.binding, table_frame(),
                      robot().default_state(), out.plan);
    return out;
  }();
  return p;
}

Eigen::Isometry3d tool_at(const Eigen::VectorXd& q) {
  return forward_kinematics(robot(), q)[static_cast<std::size_t>(robot().tool_link(Hand::kRight))];
}

TEST(TaskPlanner, PegInHoleSubSkillsBecomeGuardedMovesOfThePlace) {
  const PlannedPeg& p = planned_peg();
  const auto& skills = p.s.task.behaviour->sub_skills;
  ASSERT_EQ(skills.size(), 2u);
  for (const auto& a : p.plan.actions) EXPECT_TRUE(a.done) << a.explanation;
  ASSERT_TRUE(p.plan.complete);
  EXPECT_FALSE(p.plan.actions[1].behaviour_fallback) << *p.plan.actions[1].behaviour_fallback;
  EXPECT_NE(p.plan.actions[1].explanation.find(
                "as guarded moves (slide_translation along -z, make_contact_translation along -z)"),
            std::string::npos)
      << p.plan.actions[1].explanation;
  // The release: a transport to where the sub-skills start, their guarded
  // moves in order in place of the place motion, the release, the retreat.
  std::vector<MotionKind> release_kinds;
  std::vector<const TaskMotion*> guarded;
  for (const auto& m : p.plan.motions)
    if (m.action == 1) {
      release_kinds.push_back(m.kind);
      if (m.kind == MotionKind::kGuardedMove) guarded.push_back(&m);
    }
  EXPECT_EQ(release_kinds,
            (std::vector<MotionKind>{MotionKind::kTransport, MotionKind::kGuardedMove,
                                     MotionKind::kGuardedMove, MotionKind::kRelease,
                                     MotionKind::kRetreat}));
  ASSERT_EQ(guarded.size(), 2u);
  EXPECT_EQ(guarded[0]->guarded->kind, api::SubSkillKind::kSlideTranslation);
  EXPECT_EQ(guarded[1]->guarded->kind, api::SubSkillKind::kMakeContactTranslation);
  for (std::size_t k = 0; k < 2; ++k) {
    const GuardedMotion& g = *guarded[k]->guarded;
    EXPECT_EQ(g.sub_skill, static_cast<int>(k));
    EXPECT_TRUE(g.move.direction.isApprox(-Eigen::Vector3d::UnitZ()));
    EXPECT_DOUBLE_EQ(g.travel, skills[k].distance);  // the demonstrated travel
    EXPECT_NEAR(g.move.max_travel, 1.5 * skills[k].distance, 1e-12);
    EXPECT_EQ(guarded[k]->hand, Hand::kRight);  // the arm that holds the peg
    EXPECT_EQ(guarded[k]->plan->group, "right_arm");
  }
  // The tool follows each sub-skill's line and travel: between the steps
  // too (every trajectory point), off the line and at the end.
  const Group& arm = robot().group("right_arm");
  double off_line = 0, end_error = 0, turn = 0;
  for (const TaskMotion* m : guarded) {
    const auto it = std::find_if(p.plan.motions.begin(), p.plan.motions.end(),
                                 [&](const TaskMotion& x) { return &x == m; });
    ASSERT_NE(it, p.plan.motions.begin());
    const Eigen::VectorXd from = std::prev(it)->plan->goal_state;
    const Eigen::Isometry3d t0 = tool_at(from);
    const Eigen::Vector3d dir = table_frame().linear() * m->guarded->move.direction;
    Eigen::VectorXd q = from;
    const Eigen::MatrixXd& positions = m->plan->trajectory.positions;
    for (Eigen::Index c = 0; c < positions.cols(); ++c) {
      for (std::size_t k = 0; k < arm.variables.size(); ++k)
        q[arm.variables[k]] = positions(static_cast<Eigen::Index>(k), c);
      const Eigen::Isometry3d t = tool_at(q);
      const Eigen::Vector3d d = t.translation() - t0.translation();
      off_line = std::max(off_line, (d - d.dot(dir) * dir).norm());
      turn = std::max(turn, Eigen::AngleAxisd(t0.linear().transpose() * t.linear()).angle());
    }
    const Eigen::Vector3d want = t0.translation() + m->guarded->travel * dir;
    end_error = std::max(end_error, (tool_at(m->plan->goal_state).translation() - want).norm());
  }
  std::cout << "guarded moves: tool off its line at most " << off_line * 1e3 << " mm, end error "
            << end_error * 1e3 << " mm, turn " << turn * 1e3 << " mrad\n";
  EXPECT_LT(off_line, 1e-3);
  EXPECT_LT(end_error, 1e-3);
  EXPECT_LT(turn, 2e-3);
  // Executed: the peg stands in the hole, its bottom on the contact the
  // make-contact reached (the hole's bottom, 1 cm above the table), centred.
  ASSERT_EQ(p.run.goals.size(), 1u);
  EXPECT_TRUE(p.run.goal_reached) << "error " << p.run.goals[0].error << " m";
  const Eigen::Vector3d peg =
      table_frame().inverse() * p.run.scene.object("peg").pose.translation();
  const Eigen::Vector3d hole =
      table_frame().inverse() * p.s.scene.object("hole").pose.translation();
  const double bottom = peg.z() - 0.03;
  std::cout
      << "peg in the hole: bottom " << bottom * 1e3 << " mm above the table (sub-skill's contact "
      << skills[1].axis_point.z() * 1e3 << " mm), " << (peg - hole).head<2>().norm() * 1e3
      << " mm off the hole's axis; the hole is "
      << (hole.head<2>() -
          (p.s.task.actions[1].position.value - p.s.task.steps[0].relation.offset_m).head<2>())
                 .norm() *
             100
      << " cm from where it was in the demonstration\n";
  EXPECT_NEAR(bottom, skills[1].axis_point.z(), 1e-3);
  EXPECT_NEAR(bottom, 0.01, 2e-3);
  EXPECT_LT((peg - hole).head<2>().norm(), 2e-3);  // the flush fit leaves none
  EXPECT_FALSE(p.run.scene.attached_object("peg"));
}

TEST(TaskPlanner, GuardedMovesThatCollideFallBackToAPlainPlace) {
  // Walls 12 cm high: the hand holding the peg's top would hit them on the
  // way down, so the sub-skills are not planned; the peg is put down as
  // without them (next to the hole: the hole itself is no free place on the
  // table) and the report says why.
  MotionPlanner planner(robot());
  const PegScene s = peg_scene(0.12);
  const TaskPlan plan = plan_task(planner, robot(), s.task, s.scene, s.binding, table_frame(),
                                  robot().default_state());
  ASSERT_EQ(plan.actions.size(), 2u);
  const ActionReport& r = plan.actions[1];
  ASSERT_TRUE(r.behaviour_fallback) << r.explanation;
  EXPECT_TRUE(r.done) << r.explanation;
  ASSERT_EQ(r.dropped.size(), 1u) << r.explanation;
  EXPECT_EQ(r.dropped[0].attribute, api::AttributeKind::kPosition);
  EXPECT_NE(r.behaviour_fallback->find(
                "the peg's sub-skills (slide_translation along -z, make_contact_translation "
                "along -z) could not be planned as guarded moves: "),
            std::string::npos)
      << *r.behaviour_fallback;
  EXPECT_NE(r.behaviour_fallback->find("collision"), std::string::npos) << *r.behaviour_fallback;
  EXPECT_NE(r.explanation.find(" The peg's sub-skills"), std::string::npos) << r.explanation;
  for (const auto& m : plan.motions) EXPECT_NE(m.kind, MotionKind::kGuardedMove);
  const auto sentences = fallback_sentences(s.task, plan);
  EXPECT_NE(std::find_if(sentences.begin(), sentences.end(),
                         [](const std::string& x) {
                           return x.find("could not be planned as guarded moves") !=
                                  std::string::npos;
                         }),
            sentences.end());
}

TEST(TaskPlanner, BadSubSkillsAreNamed) {
  MotionPlanner planner(robot());
  PegScene s = peg_scene();
  s.task.behaviour->sub_skills[1].direction = Eigen::Vector3d(0, 0, -2);
  try {
    (void)plan_task(planner, robot(), s.task, s.scene, s.binding, table_frame(),
                    robot().default_state());
    ADD_FAILURE() << "no error";
  } catch (const PlanningError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadRequest);
    EXPECT_EQ(e.field(), "task.behaviour.sub_skills[1].direction");
  }
  s = peg_scene();
  s.task.behaviour->sub_skills[0].action_index = 7;
  try {
    (void)plan_task(planner, robot(), s.task, s.scene, s.binding, table_frame(),
                    robot().default_state());
    ADD_FAILURE() << "no error";
  } catch (const PlanningError& e) {
    EXPECT_EQ(e.field(), "task.behaviour.sub_skills[0].action_index");
  }
}

// A thinned trajectory keeps every waypoint (where the motion comes to
// rest): between two waypoints the planned motion is a straight joint-space
// line, so the path through the kept waypoints is the certified one. Evenly
// spread points alone cut the corners.
TEST(PlanDocument, ThinnedTrajectoriesKeepEveryWaypoint) {
  const PlannedPeg& p = planned_peg();
  MatchResult match;
  match.binding = p.s.binding;
  PlanRecord rec;
  rec.plan_id = "peg-thin";
  rec.task = &p.s.task;
  rec.match = &match;
  rec.plan = &p.plan;
  rec.start = robot().default_state();
  PlanJsonOptions o;
  o.max_points = 4;
  const nlohmann::json doc = plan_to_json(rec, robot(), o);
  std::size_t checked = 0, thinned = 0, inner_waypoints = 0;
  for (const auto& a : doc.at("actions")) {
    std::vector<const TaskMotion*> planned;
    for (const auto& m : p.plan.motions)
      if (m.action == a.at("index").get<int>()) planned.push_back(&m);
    ASSERT_EQ(planned.size(), a.at("motions").size());
    for (std::size_t k = 0; k < planned.size(); ++k) {
      if (!planned[k]->plan) continue;
      const JointTrajectory& full = planned[k]->plan->trajectory;
      const auto& kept = a.at("motions").at(k).at("trajectory").at("points");
      std::vector<double> times;
      for (const auto& pt : kept)
        times.push_back(pt.at("time_from_start").at("sec").get<double>() +
                        pt.at("time_from_start").at("nanosec").get<double>() * 1e-9);
      std::size_t rest = 0;
      for (std::size_t i = 0; i < full.size(); ++i) {
        const bool at_rest = (full.velocities.col(static_cast<Eigen::Index>(i)).array() == 0).all();
        if (!at_rest) continue;
        ++rest;
        inner_waypoints += i > 0 && i + 1 < full.size();
        EXPECT_TRUE(
            std::any_of(times.begin(), times.end(),
                        [&](double t) { return std::abs(t - full.time_from_start[i]) < 1e-6; }))
            << "waypoint at " << full.time_from_start[i] << " s dropped";
      }
      EXPECT_LE(kept.size(), 4 + rest);
      thinned += kept.size() < full.size();
      ++checked;
    }
  }
  EXPECT_GT(checked, 0u);
  EXPECT_GT(thinned, 0u);
  EXPECT_GT(inner_waypoints, 0u)
      << "no trajectory with a waypoint between its ends: the test would not see one dropped";
}

TEST(PlanDocument, GuardedMovesAreMotionsWithTheirSubSkill) {
  const PlannedPeg& p = planned_peg();
  MatchResult match;
  match.binding = p.s.binding;
  match.objects = {{"peg", "peg", "peg", 0, 0}, {"hole", "hole", "hole", 0, 0}};
  PlanRecord rec;
  rec.plan_id = "peg-1";
  rec.task = &p.s.task;
  rec.match = &match;
  rec.plan = &p.plan;
  rec.execution = &p.run;
  rec.table = table_frame();
  rec.start = robot().default_state();
  rec.scene_source = "request";
  // Through text and back, then against the schema.
  const nlohmann::json doc = nlohmann::json::parse(plan_to_json(rec, robot()).dump());
  const ::pbd::test::JsonSchema schema(std::string(PBD_SCHEMA_DIR) + "/plan.schema.json");
  EXPECT_EQ(schema.validate(doc), std::vector<std::string>{});
  const auto& motions = doc.at("actions").at(1).at("motions");
  EXPECT_TRUE(doc.at("actions").at(1).at("behaviour_fallback").is_null());
  std::vector<std::string> kinds;
  for (const auto& m : motions) kinds.push_back(m.at("kind"));
  EXPECT_EQ(kinds, (std::vector<std::string>{"transport", "guarded_move", "guarded_move", "release",
                                             "retreat"}));
  const auto& skills = p.s.task.behaviour->sub_skills;
  for (std::size_t k = 0; k < 2; ++k) {
    const auto& m = motions.at(k + 1);
    const auto& g = m.at("sub_skill");
    const GuardedMotion& want =
        *std::find_if(p.plan.motions.begin(), p.plan.motions.end(), [&](const TaskMotion& x) {
           return x.guarded && x.guarded->sub_skill == static_cast<int>(k);
         })->guarded;
    EXPECT_EQ(g.at("index"), static_cast<int>(k));
    EXPECT_EQ(g.at("kind"), std::string(api::to_string(skills[k].kind)));
    EXPECT_EQ(g.at("direction"), nlohmann::json::array({0.0, 0.0, -1.0}));
    EXPECT_EQ(g.at("stop"), k == 0 ? "state_change" : "contact");
    EXPECT_NEAR(g.at("travel").get<double>(), want.travel, 1e-5);
    EXPECT_NEAR(g.at("max_travel").get<double>(), want.move.max_travel, 1e-5);
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(g.at("axis_point")[c].get<double>(), want.move.axis_point[c], 1e-5);
    EXPECT_EQ(g.at("environment_object"), "hole");
    EXPECT_EQ(m.at("planner"), "guarded_move");
    EXPECT_GT(m.at("trajectory").at("duration_s").get<double>(), 0.0);
  }
  // Every other motion says it performs no sub-skill.
  EXPECT_TRUE(motions.at(0).at("sub_skill").is_null());
  EXPECT_TRUE(doc.at("execution").at("goal_reached").get<bool>());
  // The schema knows the shape: a guarded move without its direction is caught.
  auto bad = doc;
  bad["actions"][1]["motions"][1]["sub_skill"].erase("direction");
  EXPECT_EQ(schema.validate(bad).size(), 1u);
}

}  // namespace
}  // namespace pbd::planning
