#include <gtest/gtest.h>

#include <chrono>

#include "pbd/planning/collision/collision.hpp"
#include "pbd/planning/error/error.hpp"
#include "pbd/planning/motion/planner.hpp"
#include "pbd/planning/robot/kinematics.hpp"
#include "reference_checker.hpp"
#include "robot_fixture.hpp"
#include "scene_fixture.hpp"

namespace pbd::planning {
namespace {

using api::Hand;
using test::robot;

Eigen::Isometry3d down_at(const Eigen::Vector3d& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  t.translation() = p;
  return t;
}

// Joint goal of an arm reaching `target`, collision-free in `scene`.
Eigen::VectorXd arm_goal(const Scene& scene, Hand h, const Eigen::Isometry3d& target,
                         const Eigen::VectorXd& seed) {
  CollisionChecker c(robot(), scene);
  IkOptions o;
  o.accept = [&](const Eigen::VectorXd& q) { return !c.in_collision(q); };
  o.max_attempts = 200;
  const auto r = solve_ik(robot(), robot().arm(h), target, seed, o);
  EXPECT_TRUE(r) << r.error().message;
  Eigen::VectorXd g(7);
  for (int i = 0; i < 7; ++i)
    g[i] = (r ? r.value() : seed)[robot().arm(h).variables[static_cast<std::size_t>(i)]];
  return g;
}

void expect_good_plan(const Scene& scene, const Plan& p, const Eigen::VectorXd& start,
                      const Eigen::VectorXd& goal) {
  const Group& g = robot().group(p.group);
  ASSERT_GE(p.path.size(), 2u);
  Eigen::VectorXd from(static_cast<Eigen::Index>(g.variables.size()));
  for (std::size_t i = 0; i < g.variables.size(); ++i)
    from[static_cast<Eigen::Index>(i)] = start[g.variables[i]];
  EXPECT_TRUE(p.path.front().isApprox(from, 1e-9));
  EXPECT_TRUE(p.path.back().isApprox(goal, 1e-9));
  const JointTrajectory& t = p.trajectory;
  ASSERT_FALSE(t.empty());
  EXPECT_TRUE(t.positions.col(0).isApprox(from, 1e-9));
  EXPECT_TRUE(t.positions.col(t.positions.cols() - 1).isApprox(goal, 1e-9));
  EXPECT_EQ(p.trajectory.joint_names.size(), g.variables.size());
  // The plain FCL checker, at a finer spacing than the planner's, agrees.
  EXPECT_TRUE(reference::trajectory_collision_free(robot(), scene, p.group, start, p.path))
      << p.planner << " path of " << p.path.size();
  for (Eigen::Index c = 0; c < t.positions.cols(); ++c)
    for (std::size_t i = 0; i < g.variables.size(); ++i) {
      const auto j = static_cast<Eigen::Index>(i);
      EXPECT_LE(std::abs(t.velocities(j, c)), robot().max_velocity()[g.variables[i]] * (1 + 1e-9));
      EXPECT_GE(t.positions(j, c), robot().lower()[g.variables[i]] - 1e-9);
      EXPECT_LE(t.positions(j, c), robot().upper()[g.variables[i]] + 1e-9);
    }
}

// A thin wall between the right hand's start and goal.
Scene wall_scene() {
  Scene s = test::table_scene();
  Eigen::Isometry3d wall = Eigen::Isometry3d::Identity();
  wall.translation() = Eigen::Vector3d(0.60, -0.16, 0.75 + 0.002 + 0.20);
  s.add_object({"wall", Shape::box(0.40, 0.02, 0.40), wall});
  return s;
}

struct WallProblem {
  Scene scene = wall_scene();
  Eigen::VectorXd start, goal;
  WallProblem() {
    start = robot().default_state();
    const Eigen::VectorXd s = arm_goal(scene, Hand::kRight, down_at({0.60, -0.30, 1.00}), start);
    for (int i = 0; i < 7; ++i)
      start[robot().arm(Hand::kRight).variables[static_cast<std::size_t>(i)]] = s[i];
    goal = arm_goal(scene, Hand::kRight, down_at({0.60, -0.02, 1.00}), start);
  }
};

TEST(Planner, DirectWhenTheLineIsFree) {
  const Scene scene = test::table_scene();
  MotionPlanner planner(robot());
  const Eigen::VectorXd start = robot().default_state();
  const Eigen::VectorXd goal = arm_goal(scene, Hand::kRight, down_at({0.60, -0.35, 0.95}), start);
  const auto r = planner.plan(scene, "right_arm", start, goal);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r.value().direct);
  EXPECT_EQ(r.value().planner, "direct");
  expect_good_plan(scene, r.value(), start, goal);
}

TEST(Planner, AroundAWallWithEveryPlannerAsked) {
  const WallProblem w;
  MotionPlanner planner(robot());
  // Each twice: the second time the planner's OMPL planner is cleared and
  // used again (MotionPlanner keeps it per group).
  for (const char* name : {"RRTConnect", "RRTConnect", "BiTRRT", "BiTRRT", "PRM", "PRM", "KPIECE1",
                           "KPIECE1", "BiEST", "BiEST"}) {
    PlannerOptions o;
    o.planner = name;
    o.time_budget = 5;
    const auto r = planner.plan(w.scene, "right_arm", w.start, w.goal, o);
    ASSERT_TRUE(r) << name << ": " << r.error().message;
    EXPECT_FALSE(r.value().direct);
    EXPECT_EQ(r.value().planner, name);
    EXPECT_LT(r.value().planning_time, o.time_budget);
    expect_good_plan(w.scene, r.value(), w.start, w.goal);
  }
}

TEST(Planner, BothArmsForAHandOver) {
  const Scene scene = test::table_scene();
  MotionPlanner planner(robot());
  const Eigen::VectorXd start = robot().default_state();
  // Both hands meet above the table centre, palms facing.
  Eigen::Isometry3d right = Eigen::Isometry3d::Identity(), left = Eigen::Isometry3d::Identity();
  right.linear() << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // z towards +y (the left hand)
  right.translation() = Eigen::Vector3d(0.65, -0.10, 1.05);
  left.linear() << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // z towards -y
  left.translation() = Eigen::Vector3d(0.65, 0.10, 1.05);
  const Eigen::VectorXd gr = arm_goal(scene, Hand::kRight, right, start);
  const Eigen::VectorXd gl = arm_goal(scene, Hand::kLeft, left, start);
  Eigen::VectorXd goal(14);
  goal << gl, gr;  // both_arms = left_arm then right_arm
  PlannerOptions o;
  o.time_budget = 5;
  const auto r = planner.plan(scene, "both_arms", start, goal, o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r.value().trajectory.joint_names.size(), 14u);
  expect_good_plan(scene, r.value(), start, goal);
  const LinkPoses p = forward_kinematics(robot(), r.value().goal_state);
  EXPECT_NEAR((p[static_cast<std::size_t>(robot().tool_link(Hand::kLeft))].translation() -
               p[static_cast<std::size_t>(robot().tool_link(Hand::kRight))].translation())
                  .norm(),
              0.20, 1e-3);
}

TEST(Planner, ThePoseOfAHand) {
  const Scene scene = test::table_scene();
  MotionPlanner planner(robot());
  const Eigen::Isometry3d target = down_at({0.60, 0.02, 1.00});
  const auto r = planner.plan_to_pose(scene, "left_arm", robot().default_state(), target);
  ASSERT_TRUE(r) << r.error().message;
  const LinkPoses p = forward_kinematics(robot(), r.value().goal_state);
  EXPECT_LT(pose_error(target, p[static_cast<std::size_t>(robot().tool_link(Hand::kLeft))]).norm(),
            2e-3);
  const auto far =
      planner.plan_to_pose(scene, "left_arm", robot().default_state(), down_at({2.0, 0.0, 0.95}));
  ASSERT_FALSE(far);
  EXPECT_EQ(far.error().status, PlanStatus::kNoIkSolution);
}

TEST(Planner, CarriesAHeldObject) {
  MotionPlanner planner(robot());
  WallProblem w;
  // The right hand holds a bottle that must clear the wall too.
  const Eigen::VectorXd start = w.start;
  const int tcp = robot().tool_link(Hand::kRight);
  const Eigen::Isometry3d hand = forward_kinematics(robot(), start)[static_cast<std::size_t>(tcp)];
  w.scene.add_object(
      {"bottle", Shape::cylinder(0.03, 0.16), hand * Eigen::Translation3d(0, 0, 0.02)});
  w.scene.attach("bottle", tcp, hand, robot().hand_links(Hand::kRight));
  PlannerOptions o;
  o.time_budget = 5;
  const auto r = planner.plan(w.scene, "right_arm", start, w.goal, o);
  ASSERT_TRUE(r) << r.error().message;
  expect_good_plan(w.scene, r.value(), start, w.goal);
}

template <class F>
void expect_error(ErrorKind kind, const std::string& mention, F&& f) {
  try {
    f();
    ADD_FAILURE() << "no error, expected " << to_string(kind);
  } catch (const PlanningError& e) {
    EXPECT_EQ(e.kind(), kind) << e.what();
    EXPECT_NE(std::string(e.what()).find(mention), std::string::npos) << e.what();
  }
}

TEST(Planner, BadInputIsATypedError) {
  const Scene scene = test::table_scene();
  MotionPlanner planner(robot());
  const Eigen::VectorXd home = robot().default_state();
  const Eigen::VectorXd goal = arm_goal(scene, Hand::kRight, down_at({0.60, -0.35, 0.95}), home);
  // A start with the right hand in the table.
  Eigen::VectorXd in_table = home;
  const Eigen::VectorXd low = arm_goal(Scene{}, Hand::kRight, down_at({0.60, -0.35, 0.74}), home);
  for (int i = 0; i < 7; ++i)
    in_table[robot().arm(Hand::kRight).variables[static_cast<std::size_t>(i)]] = low[i];
  expect_error(ErrorKind::kStartInCollision, "table",
               [&] { (void)planner.plan(scene, "right_arm", in_table, goal); });
  expect_error(ErrorKind::kGoalInCollision, "table",
               [&] { (void)planner.plan(scene, "right_arm", home, low); });
  Eigen::VectorXd beyond = goal;
  beyond[1] = 2.0;  // S2 is limited to 94 degrees
  expect_error(ErrorKind::kGoalOutsideLimits, "right_s2",
               [&] { (void)planner.plan(scene, "right_arm", home, beyond); });
  expect_error(ErrorKind::kBadState, "goal",
               [&] { (void)planner.plan(scene, "right_arm", home, goal.head(3)); });
  expect_error(ErrorKind::kBadState, "start",
               [&] { (void)planner.plan(scene, "right_arm", home.head(5), goal); });
  expect_error(ErrorKind::kMissingGroup, "tail",
               [&] { (void)planner.plan(scene, "tail", home, goal); });
  PlannerOptions o;
  o.planner = "Dijkstra";
  expect_error(ErrorKind::kUnknownPlanner, "Dijkstra",
               [&] { (void)planner.plan(scene, "right_arm", home, goal, o); });
  o = {};
  o.time_budget = 0;
  expect_error(ErrorKind::kBadRequest, "time_budget",
               [&] { (void)planner.plan(scene, "right_arm", home, goal, o); });
  o = {};
  o.allowed_contacts.push_back({"saucer", {}});
  expect_error(ErrorKind::kUnknownObject, "saucer",
               [&] { (void)planner.plan(scene, "right_arm", home, goal, o); });
}

// What a request comes to: a plan (checked with plain FCL unless contacts
// are allowed) or the kind of failure or input error.
std::string outcome(MotionPlanner& planner, const Scene& scene, const Eigen::VectorXd& start,
                    const Eigen::VectorXd& goal, const PlannerOptions& o = {}) {
  try {
    const auto r = planner.plan(scene, "right_arm", start, goal, o);
    if (!r) return std::string(to_string(r.error().status));
    const bool free =
        !o.allowed_contacts.empty() ||
        reference::trajectory_collision_free(robot(), scene, "right_arm", start, r.value().path);
    return free ? "planned" : "collides";
  } catch (const PlanningError& e) {
    return std::string(to_string(e.kind()));
  }
}

Eigen::VectorXd with_arm(Eigen::VectorXd q, Hand h, const Eigen::VectorXd& arm) {
  for (int i = 0; i < 7; ++i) q[robot().arm(h).variables[static_cast<std::size_t>(i)]] = arm[i];
  return q;
}

// A planner keeps the last request's compiled collision checker per group
// (see planner.cpp, CheckerCache). Every input it is made from changes
// here in turn, back and forth, and one planner must answer each request
// as a new planner does: a block between the fingers at the goal added,
// moved away, and contact with it allowed; a rod held in the hand; the
// other arm moved into the way (joints outside the group). The start's
// own group values are not an input (the raised start shares the home
// start's checker).
TEST(Planner, ReusesItsCollisionCheckerOnlyForTheSameInputs) {
  const Scene base = test::table_scene();
  const Eigen::VectorXd home = robot().default_state();
  const Eigen::VectorXd goal = arm_goal(base, Hand::kRight, down_at({0.60, -0.05, 1.00}), home);
  const int tcp = robot().tool_link(Hand::kRight);
  const Eigen::Isometry3d hand = forward_kinematics(
      robot(), with_arm(home, Hand::kRight, goal))[static_cast<std::size_t>(tcp)];

  Scene blocked = base;
  blocked.add_object({"block", Shape::sphere(0.045), hand});
  Scene moved = blocked;
  moved.move_object("block", down_at({1.60, 0.0, 1.00}));
  PlannerOptions allow;
  allow.allowed_contacts.push_back({"block", robot().hand_links(Hand::kRight)});
  // A rod in the raised hand, 0.3 m down the tool axis from the tool
  // point: at the goal it reaches through the table top.
  const Eigen::VectorXd raised = with_arm(
      home, Hand::kRight, arm_goal(base, Hand::kRight, down_at({0.55, -0.30, 1.12}), home));
  const Eigen::Isometry3d raised_hand =
      forward_kinematics(robot(), raised)[static_cast<std::size_t>(tcp)];
  Scene holding = base;
  holding.add_object(
      {"rod", Shape::cylinder(0.01, 0.30), raised_hand * Eigen::Translation3d(0, 0, 0.15)});
  holding.attach("rod", tcp, raised_hand, robot().hand_links(Hand::kRight));
  // The left arm where the right one goes.
  const Eigen::VectorXd in_the_way =
      with_arm(home, Hand::kLeft, arm_goal(base, Hand::kLeft, down_at({0.60, 0.04, 1.00}), home));

  struct Case {
    const char* what;
    const Scene& scene;
    const Eigen::VectorXd& start;
    PlannerOptions options;
  };
  const std::vector<Case> cases = {{"base", base, home, {}},
                                   {"blocked", blocked, home, {}},
                                   {"block moved", moved, home, {}},
                                   {"contact allowed", blocked, home, allow},
                                   {"raised", base, raised, {}},
                                   {"holding", holding, raised, {}},
                                   {"left arm in the way", base, in_the_way, {}}};
  std::vector<std::string> fresh;
  for (const Case& c : cases) {
    MotionPlanner planner(robot());
    fresh.push_back(outcome(planner, c.scene, c.start, goal, c.options));
  }
  // Each change matters: it changes the outcome of the case before it.
  EXPECT_EQ(fresh, (std::vector<std::string>{"planned", "goal_in_collision", "planned", "planned",
                                             "planned", "goal_in_collision", "goal_in_collision"}));
  MotionPlanner planner(robot());
  for (const std::size_t k : {0, 0, 1, 1, 2, 1, 3, 1, 0, 4, 5, 5, 4, 0, 6, 0, 6, 3, 2}) {
    const Case& c = cases[k];
    EXPECT_EQ(outcome(planner, c.scene, c.start, goal, c.options), fresh[k]) << c.what;
  }
}

constexpr double kSlack = 0.25;  // s, see NeverRunsPastItsBudget

TEST(Planner, NeverRunsPastItsBudget) {
  const WallProblem w;
  MotionPlanner planner(robot());
  int timeouts = 0;
  for (const double budget : {0.001, 0.003, 0.01, 0.03}) {
    for (const char* name : {"RRT", "RRTConnect"}) {
      PlannerOptions o;
      o.planner = name;
      o.time_budget = budget;
      const auto t0 = std::chrono::steady_clock::now();
      const auto r = planner.plan(w.scene, "right_arm", w.start, w.goal, o);
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      // A plan comes back within its budget or not at all. The planner stops
      // every collision check at its deadline, so what it overruns is the
      // scheduler's: on a loaded two-core machine (ctest -j2 beside other
      // work, a CI host) a thread can wait for a core for a while. kSlack
      // is generous for that and still far below what a planner that ignored
      // its budget would take (its default is 5 s, the wall problem needs
      // more than the budgets tried here).
      if (r) {
        EXPECT_LE(r.value().planning_time, budget + kSlack);
      } else {
        EXPECT_EQ(r.error().status, PlanStatus::kTimeout) << r.error().message;
        EXPECT_LE(r.error().elapsed, budget + kSlack);
        EXPECT_NE(r.error().message.find("time budget"), std::string::npos);
        ++timeouts;
      }
      EXPECT_LE(elapsed, budget + kSlack) << name << " with " << budget << " s";
    }
  }
  EXPECT_GT(timeouts, 0);
  {
    // A budget shorter than the set-up of a request: out of time at once.
    PlannerOptions o;
    o.time_budget = 1e-6;
    const auto r = planner.plan(w.scene, "right_arm", w.start, w.goal, o);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().status, PlanStatus::kTimeout);
  }
  // An optimising planner uses all of its budget and still stops in time.
  PlannerOptions o;
  o.planner = "RRTstar";
  o.time_budget = 0.2;
  const auto r = planner.plan(w.scene, "right_arm", w.start, w.goal, o);
  if (r) {
    EXPECT_LE(r.value().planning_time, 0.2 + kSlack);
  } else {
    EXPECT_LE(r.error().elapsed, 0.2 + kSlack);
  }
}

}  // namespace
}  // namespace pbd::planning
