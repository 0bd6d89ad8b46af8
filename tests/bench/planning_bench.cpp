// pbd's motion planner against plain OMPL RRTConnect + FCL with default
// settings, on a fixed suite of table problems, in one program:
//
//   build/tests/planning_bench            (or ./run.sh bench)
//
// Problems (22): single-arm reaches above and beside objects, placing a held
// cup behind / left of / right of / in front of objects, hand-overs with
// both arms (14-DOF), narrow gaps between objects, and over a wall. Both
// planners get the same start state and the same joint-space goal (found
// once by pbd's collision-aware IK) and the same 5 s budget.
//
// Baseline: og::SimpleSetup with og::RRTConnect, everything at OMPL's
// defaults (range, goal bias, state validity checking resolution 1 % of the
// space's extent, the discrete motion validator), and plain FCL: the
// reference checker (a DynamicAABBTreeCollisionManager per side, every body
// moved on every query). Its SimpleSetup and checker are made before the
// clock starts and only solve() is timed; pbd's whole plan() call is timed
// (collision set-up, start and goal checks, straight line, planning,
// shortcutting, time parameterisation).
//
// A run succeeds when the planner returns an exact path within the budget
// AND that path is collision-free by plain FCL checked every 5 mm of robot
// motion (a path that clips an obstacle between the planner's checks fails).
// Printed: per problem and overall success rate and median planning time
// (failed runs count with the time they took), and the ratio
// pbd median / baseline median, for pbd as configured by default (every
// motion certified: the sphere model's distances, FCL's within 4 mm) and
// with discrete checks only (certify = false, 2 cm apart). Goal: success
// >= 99 % and >= the baseline's, median ratio <= 0.2. Wall time by default;
// PBD_BENCH_CPU_TIME=1 times by thread CPU time instead (loaded machines).
// PBD_BENCH_RANGE=<rad> sets pbd's PlannerOptions::range (the planner's
// step; 0, the default, is OMPL's: a fifth of the space's extent, about
// 3.5 rad for one arm), for trying other steps; the baseline keeps OMPL's.

#include <benchmark/benchmark.h>

#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <map>
#include <string>
#include <vector>

#include "pbd/planning/collision/collision.hpp"
#include "pbd/planning/motion/planner.hpp"
#include "pbd/planning/robot/kinematics.hpp"
#include "reference_checker.hpp"

namespace {

using namespace pbd::planning;
using pbd::api::Hand;
namespace ob = ompl::base;
namespace og = ompl::geometric;
using Clock = std::chrono::steady_clock;

// Seconds since `t0` (Clock) or `c0` (this thread's CPU time): with
// PBD_BENCH_CPU_TIME set, runs are timed by CPU time, which a machine shared
// with other work inflates less than wall time (both planners run in this
// thread).
double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}
double elapsed(Clock::time_point t0, double c0) {
  return std::getenv("PBD_BENCH_CPU_TIME")
             ? cpu_seconds() - c0
             : std::chrono::duration<double>(Clock::now() - t0).count();
}

constexpr int kRuns = 10;        // per problem and planner
constexpr double kBudget = 5.0;  // s, both planners

const RobotModel& robot() {
  static const RobotModel m =
      RobotModel::load(PBD_ROBOT_DIR "/pbd_dual_pa10.urdf", PBD_ROBOT_DIR "/pbd_dual_pa10.srdf");
  return m;
}

Eigen::Isometry3d pose(const Eigen::Vector3d& p, const Eigen::Matrix3d& R) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = R;
  t.translation() = p;
  return t;
}
Eigen::Matrix3d down() { return (Eigen::Matrix3d() << 1, 0, 0, 0, -1, 0, 0, 0, -1).finished(); }
// Tool z horizontal along +x (reaching forward), closing along y.
Eigen::Matrix3d forward() { return (Eigen::Matrix3d() << 0, 0, 1, 0, 1, 0, -1, 0, 0).finished(); }

constexpr double kTable = 0.75;
Eigen::Isometry3d on_table(double x, double y, double height) {
  return pose({x, y, kTable + 0.002 + height / 2}, Eigen::Matrix3d::Identity());
}

Scene table_scene() {
  Scene s;
  Table t;
  t.pose.translation() = Eigen::Vector3d(0.75, 0, kTable);
  t.size = Eigen::Vector2d(0.8, 1.2);
  s.set_table(t);
  // Each arm works on its own side of the table (the right arm reaches
  // y <= 0 only, and less of it further out): the scene is laid out so.
  s.add_object({"plate", Shape::cylinder(0.10, 0.02), on_table(0.62, -0.20, 0.02)});
  s.add_object({"bottle", Shape::cylinder(0.035, 0.25), on_table(0.74, -0.34, 0.25)});
  s.add_object({"box", Shape::box(0.08, 0.08, 0.15), on_table(0.65, 0.22, 0.15)});
  s.add_object({"tall", Shape::box(0.06, 0.06, 0.30), on_table(0.80, 0.15, 0.30)});
  return s;
}

struct Problem {
  std::string name, category, group;
  Scene scene;
  Eigen::VectorXd start, goal;  // full state; group variables
};

// Collision-free IK for `h` reaching `target` in `scene`, the other joints
// from `seed`; aborts the program if there is none (a broken problem).
Eigen::VectorXd ik(const Scene& scene, Hand h, const Eigen::Isometry3d& target,
                   const Eigen::VectorXd& seed) {
  CollisionChecker c(robot(), scene);
  IkOptions o;
  o.max_attempts = 300;
  // Goals keep 2 mm from everything (1 mm between two links of the arm,
  // which both count as moving): a goal touching an obstacle is a
  // different (contact) problem.
  o.accept = [&](const Eigen::VectorXd& q) { return c.clearance(q, 0.001) >= 0.001; };
  const auto r = solve_ik(robot(), robot().arm(h), target, seed, o);
  if (!r) {
    std::fprintf(stderr, "benchmark problem unreachable: %s at (%.2f %.2f %.2f)\n",
                 r.error().message.c_str(), target.translation().x(), target.translation().y(),
                 target.translation().z());
    std::exit(1);
  }
  return r.value();
}

Eigen::VectorXd group_values(const std::string& group, const Eigen::VectorXd& full) {
  const auto& vars = robot().group(group).variables;
  Eigen::VectorXd g(static_cast<Eigen::Index>(vars.size()));
  for (std::size_t i = 0; i < vars.size(); ++i) g[static_cast<Eigen::Index>(i)] = full[vars[i]];
  return g;
}

Problem reach(const std::string& name, Hand h, const Eigen::Isometry3d& target,
              Scene scene = table_scene(), const std::string& category = "reach") {
  Problem p{name,
            category,
            std::string(pbd::api::to_string(h)) + "_arm",
            std::move(scene),
            robot().default_state(),
            {}};
  p.goal = group_values(p.group, ik(p.scene, h, target, p.start));
  return p;
}

// The right hand holds a cup (grasped from above) lifted over its start;
// the goal puts the cup down at `place` (x, y on the table).
Problem place(const std::string& name, const Eigen::Vector2d& from, const Eigen::Vector2d& to) {
  Scene scene = table_scene();
  const double h = 0.12;
  const Eigen::Isometry3d cup = on_table(from.x(), from.y(), h);
  // Tool 1 cm below the cup's top, lifted 8 cm.
  const Eigen::Isometry3d grasp =
      pose(cup.translation() + Eigen::Vector3d(0, 0, h / 2 - 0.01), down());
  const Eigen::Isometry3d lifted = pose(grasp.translation() + Eigen::Vector3d(0, 0, 0.08), down());
  Problem p{name, "place", "right_arm", scene, {}, {}};
  p.start = ik(scene, Hand::kRight, lifted, robot().default_state());
  scene.add_object({"cup", Shape::cylinder(0.04, h), cup * Eigen::Translation3d(0, 0, 0.08)});
  const int tcp = robot().tool_link(Hand::kRight);
  scene.attach("cup", tcp, forward_kinematics(robot(), p.start)[static_cast<std::size_t>(tcp)],
               robot().hand_links(Hand::kRight));
  p.scene = scene;
  const Eigen::Isometry3d put =
      pose(Eigen::Vector3d(to.x(), to.y(), grasp.translation().z() + 0.005), down());
  p.goal = group_values(p.group, ik(scene, Hand::kRight, put, p.start));
  return p;
}

Problem hand_over(const std::string& name, const Eigen::Vector3d& at) {
  Problem p{name, "hand-over", "both_arms", table_scene(), robot().default_state(), {}};
  const Eigen::Matrix3d to_left = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, 1, 0, -1, 0).finished();
  const Eigen::Matrix3d to_right = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, -1, 0, 1, 0).finished();
  Eigen::VectorXd q =
      ik(p.scene, Hand::kRight, pose(at - Eigen::Vector3d(0, 0.09, 0), to_left), p.start);
  q = ik(p.scene, Hand::kLeft, pose(at + Eigen::Vector3d(0, 0.09, 0), to_right), q);
  p.goal = group_values(p.group, q);
  return p;
}

// Two boxes with a gap 1 cm wider than the palm; the hand reaches into it.
Problem gap(const std::string& name, Hand h, double x, double y) {
  Scene s = table_scene();
  s.remove_object("plate");
  s.remove_object("box");
  const double half = 0.05 + 0.04;  // gap 0.10 m between the inner faces, boxes 0.08 m wide
  s.add_object({"gap_a", Shape::box(0.08, 0.08, 0.18), on_table(x, y - half, 0.18)});
  s.add_object({"gap_b", Shape::box(0.08, 0.08, 0.18), on_table(x, y + half, 0.18)});
  // Palm 0.10 along tool x, 0.09 along tool y: tool y across the gap; the
  // fingertips 4 cm above the table, the palm between the boxes' tops.
  return reach(name, h, pose({x, y, kTable + 0.002 + 0.16}, down()), s, "narrow gap");
}

Problem wall(const std::string& name, double x, double goal_y) {
  Scene s = table_scene();
  s.remove_object("plate");
  s.add_object({"wall", Shape::box(0.40, 0.02, 0.40), on_table(x, -0.16, 0.40)});
  Problem p{name, "wall", "right_arm", s, {}, {}};
  p.start = ik(s, Hand::kRight, pose({x, -0.30, 1.00}, down()), robot().default_state());
  p.goal = group_values(p.group, ik(s, Hand::kRight, pose({x, goal_y, 1.00}, down()), p.start));
  return p;
}

std::vector<Problem> suite() {
  std::vector<Problem> ps;
  ps.push_back(reach("right above plate", Hand::kRight, pose({0.62, -0.20, 0.88}, down())));
  ps.push_back(reach("right above bottle", Hand::kRight, pose({0.74, -0.34, 1.10}, down())));
  ps.push_back(reach("right beside bottle", Hand::kRight, pose({0.62, -0.34, 0.90}, forward())));
  ps.push_back(reach("left above box", Hand::kLeft, pose({0.65, 0.22, 1.03}, down())));
  ps.push_back(reach("left beside tall box", Hand::kLeft, pose({0.70, 0.08, 0.95}, forward())));
  ps.push_back(reach("left behind box", Hand::kLeft, pose({0.78, 0.28, 0.90}, down())));
  ps.push_back(reach("right far corner", Hand::kRight, pose({0.88, -0.36, 0.88}, down())));
  ps.push_back(place("cup behind plate", {0.50, -0.35}, {0.78, -0.20}));
  ps.push_back(place("cup left of plate", {0.50, -0.35}, {0.58, -0.05}));
  ps.push_back(place("cup right of plate", {0.50, -0.35}, {0.62, -0.38}));
  ps.push_back(place("cup in front of plate", {0.60, -0.42}, {0.47, -0.22}));
  ps.push_back(place("cup behind bottle", {0.50, -0.35}, {0.85, -0.30}));
  ps.push_back(place("cup right of bottle", {0.50, -0.35}, {0.70, -0.45}));
  ps.push_back(hand_over("hand-over centre", {0.62, 0.0, 1.05}));
  ps.push_back(hand_over("hand-over high", {0.55, 0.0, 1.15}));
  ps.push_back(hand_over("hand-over low", {0.62, 0.0, 0.98}));
  ps.push_back(gap("right into gap", Hand::kRight, 0.60, -0.15));
  ps.push_back(gap("right into far gap", Hand::kRight, 0.70, -0.22));
  ps.push_back(gap("left into gap", Hand::kLeft, 0.60, 0.15));
  ps.push_back(gap("left into far gap", Hand::kLeft, 0.70, 0.30));
  ps.push_back(wall("over wall", 0.60, -0.02));
  ps.push_back(wall("over far wall", 0.66, -0.05));
  return ps;
}

struct Outcome {
  bool ok = false;
  double seconds = 0;
};
std::map<std::string, std::vector<Outcome>> outcomes;  // "pbd/<problem>", "baseline/<problem>"

std::vector<Problem>& problems() {
  static std::vector<Problem> ps = suite();
  return ps;
}

std::vector<Eigen::VectorXd> baseline_path(const og::PathGeometric& geo, unsigned n) {
  std::vector<Eigen::VectorXd> path;
  for (std::size_t k = 0; k < geo.getStateCount(); ++k)
    path.emplace_back(Eigen::Map<const Eigen::VectorXd>(
        geo.getState(static_cast<unsigned>(k))->as<ob::RealVectorStateSpace::StateType>()->values,
        n));
  return path;
}

void BM_Pbd(benchmark::State& state, std::size_t index, bool certify) {
  const Problem& p = problems()[index];
  MotionPlanner planner(robot());
  const std::string who = certify ? "pbd" : "pbd-discrete";
  int run = 0;
  for (auto _ : state) {
    PlannerOptions o;
    o.certify = certify;
    o.time_budget = kBudget;
    o.seed = static_cast<std::uint64_t>(run++);
    if (const char* range = std::getenv("PBD_BENCH_RANGE")) o.range = std::atof(range);
    const auto t0 = Clock::now();
    const double c0 = cpu_seconds();
    const auto r = planner.plan(p.scene, p.group, p.start, p.goal, o);
    const double s = elapsed(t0, c0);
    state.SetIterationTime(s);
    const bool ok = r && reference::trajectory_collision_free(robot(), p.scene, p.group, p.start,
                                                              r.value().path);
    if (!ok && std::getenv("PBD_BENCH_VERBOSE")) {
      std::fprintf(stderr, "%s failed on %s: %s\n", who.c_str(), p.name.c_str(),
                   r ? "path collides (plain FCL, 5 mm)" : r.error().message.c_str());
      if (r) {
        reference::CollisionChecker ref(robot(), p.scene);
        CollisionChecker fast(robot(), p.scene);
        const auto& path = r.value().path;
        const auto& vars = robot().group(p.group).variables;
        for (std::size_t k = 0; k + 1 < path.size(); ++k)
          for (int i = 0; i <= 400; ++i) {
            Eigen::VectorXd q = p.start;
            const Eigen::VectorXd g = path[k] + (path[k + 1] - path[k]) * (i / 400.0);
            for (std::size_t j = 0; j < vars.size(); ++j)
              q[vars[j]] = g[static_cast<Eigen::Index>(j)];
            const auto cs = ref.contacts(q);
            if (!cs.empty()) {
              std::fprintf(stderr, "  segment %zu/%zu at %.4f: %s; fast checker says %d\n", k,
                           path.size() - 1, i / 400.0, to_string(cs.front()).c_str(),
                           fast.in_collision(q) ? 1 : 0);
              i = 401;
              k = path.size();
            }
          }
      }
    }
    outcomes[who + "/" + p.name].push_back({ok, s});
  }
}

void BM_Baseline(benchmark::State& state, std::size_t index) {
  const Problem& p = problems()[index];
  const auto& vars = robot().group(p.group).variables;
  const auto n = static_cast<unsigned>(vars.size());
  auto space = std::make_shared<ob::RealVectorStateSpace>(n);
  ob::RealVectorBounds bounds(n);
  for (unsigned i = 0; i < n; ++i) {
    bounds.setLow(i, robot().lower()[vars[i]]);
    bounds.setHigh(i, robot().upper()[vars[i]]);
  }
  space->setBounds(bounds);
  og::SimpleSetup ss(space);
  reference::CollisionChecker checker(robot(), p.scene);
  Eigen::VectorXd q = p.start;
  ss.setStateValidityChecker([&](const ob::State* s) {
    const double* x = s->as<ob::RealVectorStateSpace::StateType>()->values;
    for (unsigned i = 0; i < n; ++i) q[vars[i]] = x[i];
    return !checker.in_collision(q);
  });
  ob::ScopedState<> start(space), goal(space);
  for (unsigned i = 0; i < n; ++i) {
    start[i] = p.start[vars[i]];
    goal[i] = p.goal[i];
  }
  ss.setStartAndGoalStates(start, goal);
  ss.setPlanner(std::make_shared<og::RRTConnect>(ss.getSpaceInformation()));
  ss.setup();
  for (auto _ : state) {
    ss.clear();
    const auto t0 = Clock::now();
    const double c0 = cpu_seconds();
    const ob::PlannerStatus status = ss.solve(kBudget);
    const double s = elapsed(t0, c0);
    state.SetIterationTime(s);
    const bool ok = status == ob::PlannerStatus::EXACT_SOLUTION &&
                    reference::trajectory_collision_free(robot(), p.scene, p.group, p.start,
                                                         baseline_path(ss.getSolutionPath(), n));
    outcomes["baseline/" + p.name].push_back({ok, s});
  }
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : (v[m - 1] + v[m]) / 2;
}

struct Summary {
  int ok = 0, runs = 0;
  std::vector<double> times;
};
Summary summarise(const std::string& who, const std::vector<const Problem*>& ps) {
  Summary s;
  for (const Problem* p : ps)
    for (const auto& o : outcomes[who + "/" + p->name]) {
      s.ok += o.ok ? 1 : 0;
      ++s.runs;
      s.times.push_back(o.seconds);
    }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  ompl::RNG::setSeed(1);
  benchmark::Initialize(&argc, argv);
  for (std::size_t i = 0; i < problems().size(); ++i) {
    const std::string name = problems()[i].name;
    benchmark::RegisterBenchmark(("pbd/" + name).c_str(), BM_Pbd, i, true)
        ->Iterations(kRuns)
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("pbd-discrete/" + name).c_str(), BM_Pbd, i, false)
        ->Iterations(kRuns)
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("baseline/" + name).c_str(), BM_Baseline, i)
        ->Iterations(kRuns)
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();

  std::printf("\n%-24s %-11s %9s %11s %9s %11s %9s %11s %7s %7s\n", "problem", "category", "pbd ok",
              "median", "discr ok", "median", "base ok", "median", "ratio", "d ratio");
  std::vector<const Problem*> all;
  std::map<std::string, std::vector<const Problem*>> by_category;
  auto pct = [](const Summary& x) { return 100.0 * x.ok / std::max(1, x.runs); };
  for (const Problem& p : problems()) {
    all.push_back(&p);
    by_category[p.category].push_back(&p);
    const Summary a = summarise("pbd", {&p}), d = summarise("pbd-discrete", {&p}),
                  b = summarise("baseline", {&p});
    std::printf("%-24s %-11s %5d/%-3d %8.2f ms %5d/%-3d %8.2f ms %5d/%-3d %8.2f ms %7.3f %7.3f\n",
                p.name.c_str(), p.category.c_str(), a.ok, a.runs, median(a.times) * 1e3, d.ok,
                d.runs, median(d.times) * 1e3, b.ok, b.runs, median(b.times) * 1e3,
                median(a.times) / median(b.times), median(d.times) / median(b.times));
  }
  std::printf("\n");
  for (const auto& [cat, ps] : by_category) {
    const Summary a = summarise("pbd", ps), d = summarise("pbd-discrete", ps),
                  b = summarise("baseline", ps);
    std::printf(
        "%-11s pbd %5.1f %% %8.2f ms  discrete %5.1f %% %8.2f ms  baseline %5.1f %% %8.2f ms  "
        "ratios %.3f %.3f\n",
        cat.c_str(), pct(a), median(a.times) * 1e3, pct(d), median(d.times) * 1e3, pct(b),
        median(b.times) * 1e3, median(a.times) / median(b.times),
        median(d.times) / median(b.times));
  }
  const Summary a = summarise("pbd", all), d = summarise("pbd-discrete", all),
                b = summarise("baseline", all);
  const double ratio = median(a.times) / median(b.times),
               dratio = median(d.times) / median(b.times);
  std::printf(
      "\n%zu problems x %d runs (success = exact path within %.0f s that plain FCL finds free "
      "every 5 mm):\n",
      all.size(), kRuns, kBudget);
  std::printf(
      "  pbd (certified)          success %5.1f %%, median %8.2f ms, median ratio to baseline "
      "%.3f\n",
      pct(a), median(a.times) * 1e3, ratio);
  std::printf(
      "  pbd (discrete checks)    success %5.1f %%, median %8.2f ms, median ratio to baseline "
      "%.3f\n",
      pct(d), median(d.times) * 1e3, dratio);
  std::printf("  baseline (OMPL RRTConnect + FCL defaults) success %5.1f %%, median %8.2f ms\n",
              pct(b), median(b.times) * 1e3);
  auto verdict = [&](const Summary& x, double r) {
    return pct(x) >= 99.0 && pct(x) >= pct(b) && r <= 0.2 ? "met" : "NOT met";
  };
  std::printf(
      "goal (success >= 99 %% and >= baseline, median ratio <= 0.2): pbd %s, pbd discrete %s\n",
      verdict(a, ratio), verdict(d, dratio));
  return 0;
}
