// MotionPlanner: a request validated and prepared (the start checked in
// full, the group's cached collision checker taken or a new one compiled),
// then the straight line, else OMPL on the group's space (group_space.hpp),
// shortcuts, the final path's certification (group_checker.hpp) and its
// timing.

#include "pbd/planning/motion/planner.hpp"

#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/util/Console.h>

#include <chrono>
#include <cmath>
#include <map>
#include <optional>
#include <random>

#include "group_space.hpp"
#include "pbd/planning/collision/collision.hpp"
#include "pbd/planning/error/error.hpp"
#include "pbd/planning/robot/kinematics.hpp"

namespace pbd::planning {

namespace ob = ompl::base;
namespace og = ompl::geometric;
using motion_detail::Allocator;
using motion_detail::allocators;
using motion_detail::CheckerCache;
using motion_detail::Clock;
using motion_detail::fmt;
using motion_detail::GroupChecker;
using motion_detail::GroupSpace;

std::string_view to_string(PlanStatus s) noexcept {
  switch (s) {
    case PlanStatus::kTimeout:
      return "timeout";
    case PlanStatus::kNoPath:
      return "no_path";
    case PlanStatus::kNoIkSolution:
      return "no_ik_solution";
  }
  return "unknown";
}

namespace {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

[[noreturn]] void bad(ErrorKind k, const std::string& field, const std::string& value,
                      const std::string& why) {
  throw PlanningError(k, field, value, why);
}

std::string describe(const std::vector<Contact>& cs) {
  std::string s;
  for (std::size_t i = 0; i < cs.size(); ++i) s += (i ? "; " : "") + to_string(cs[i]);
  return s;
}

// Everything one request needs, validated. Its collision checker goes back
// to the group's cache when the request ends, however it ends.
struct Request {
  const RobotModel* model = nullptr;
  const Group* group = nullptr;
  Eigen::VectorXd start;
  Clock::time_point t0, deadline, plan_deadline;
  std::unique_ptr<GroupChecker> checker;
  Allocator allocate;
  CheckerCache* cache = nullptr;

  Request() = default;
  Request(Request&&) = default;
  Request& operator=(Request&&) = delete;
  ~Request() {
    if (cache && checker) cache->checker = checker->release_checker();
  }
};

// The request's options, group, start state and planner name checked (each
// bad one a PlanningError), into a Request without its checker.
Request validated(Clock::time_point t0, const RobotModel& m, const std::string& group,
                  const Eigen::VectorXd& start, const PlannerOptions& o) {
  Request r;
  r.t0 = t0;
  r.model = &m;
  if (!(o.time_budget > 0) || !std::isfinite(o.time_budget))
    bad(ErrorKind::kBadRequest, "planner.time_budget", fmt(o.time_budget),
        "must be a positive number of seconds");
  if (!(o.max_displacement > 0))
    bad(ErrorKind::kBadRequest, "planner.max_displacement", fmt(o.max_displacement),
        "must be positive (m)");
  r.deadline = r.t0 + std::chrono::duration_cast<Clock::duration>(
                          std::chrono::duration<double>(o.time_budget));
  r.group = &m.group(group);
  m.check_state(start, "start");
  for (int v = 0; v < m.variable_count(); ++v)
    if (start[v] < m.lower()[v] - 1e-9 || start[v] > m.upper()[v] + 1e-9)
      bad(ErrorKind::kBadState, "start[" + m.variable_joint(v).name + "]", fmt(start[v]),
          "outside the joint limits [" + fmt(m.lower()[v]) + ", " + fmt(m.upper()[v]) + "]");
  const auto it = allocators().find(o.planner);
  if (it == allocators().end()) {
    std::string names;
    for (const auto& [n, a] : allocators()) names += (names.empty() ? "" : ", ") + n;
    bad(ErrorKind::kUnknownPlanner, "planner.planner", o.planner, "not one of " + names);
  }
  r.allocate = it->second;
  r.start = start;
  return r;
}

// The restricted collision checker for group `g` from `start`: the group's
// cached one when it matches, else a new one. Throws kStartInCollision
// (the checker, if its dropped pairs were free, kept in the cache).
std::unique_ptr<CollisionChecker> start_checker(const RobotCollisionModel& robot,
                                                const Scene& scene, const Group& g,
                                                GroupSpace& space, const Eigen::VectorXd& start,
                                                const PlannerOptions& o) {
  CheckerCache& cache = space.cache;
  std::unique_ptr<CollisionChecker> checker;
  std::vector<Contact> cs;  // the start's contacts
  if (cache.matches(scene, o.allowed_contacts, start, space.others)) {
    // The pairs restrict_to() dropped were free at the cached start, and
    // what they are made of is where it was then.
    checker = std::move(cache.checker);
  } else {
    cache.checker.reset();
    checker = std::make_unique<CollisionChecker>(robot, scene);
    for (const auto& a : o.allowed_contacts) checker->allow_contact(a.object, a.links);
    // The start in full: the pairs the restriction drops (what stays put,
    // what moves rigidly together), then the restricted checker's, rather
    // than compiling a checker for every joint only for this one state.
    cs = checker->restrict_to(g.variables, start);
    if (cs.empty()) {
      cache.scene = scene;
      cache.allowed = o.allowed_contacts;
      cache.start = start;
    }
  }
  const bool keep = cs.empty();  // a cached checker's dropped pairs are free
  if (cs.size() < 8)
    for (auto& c : checker->contacts(start, 8 - cs.size())) cs.push_back(std::move(c));
  if (!cs.empty()) {
    if (keep) cache.checker = std::move(checker);
    bad(ErrorKind::kStartInCollision, "start", "",
        "the start state is in collision: " + describe(cs));
  }
  return checker;
}

Request prepare(Clock::time_point t0, const RobotCollisionModel& robot, const Scene& scene,
                const std::string& group, GroupSpace& space, const Eigen::VectorXd& start,
                const PlannerOptions& o) {
  const RobotModel& m = robot.model();
  Request r = validated(t0, m, group, start, o);
  std::unique_ptr<CollisionChecker> checker =
      start_checker(robot, scene, *r.group, space, start, o);
  // Planning ends before the budget does (at 90 % of it, at most 50 ms
  // early): OMPL does some work that cannot be interrupted (rebuilding its
  // nearest-neighbour structure in a large tree takes milliseconds), and the
  // path still has to be timed.
  const auto reserve = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(std::min(0.05, 0.1 * o.time_budget)));
  r.plan_deadline = r.deadline - reserve;
  r.checker = std::make_unique<GroupChecker>(m, scene, r.group->variables, space.link_levers, start,
                                             o.max_displacement, o.certify, std::move(checker),
                                             r.plan_deadline);
  r.cache = &space.cache;
  return r;
}

PlanResult fail(const Request& r, PlanStatus s, const std::string& why) {
  return PlanResult::fail(PlanFailure{s, why, seconds_since(r.t0)});
}

PlanResult out_of_time(const Request& r, const PlannerOptions& o) {
  return fail(r, PlanStatus::kTimeout,
              "the time budget of " + fmt(o.time_budget) + " s ran out before " + r.group->name +
                  " could be planned");
}

// Random shortcuts, then a greedy pass: drop every waypoint the straight
// line can skip. Stops at the deadline with whatever it has (always valid).
void shortcut(std::vector<Eigen::VectorXd>& path, GroupChecker& c, Clock::time_point deadline,
              std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const int tries = 3 * static_cast<int>(path.size());
  for (int t = 0; t < tries && path.size() > 2 && Clock::now() < deadline; ++t) {
    const auto n = path.size();
    std::size_t i = std::uniform_int_distribution<std::size_t>(0, n - 3)(rng);
    std::size_t j = std::uniform_int_distribution<std::size_t>(i + 2, n - 1)(rng);
    if (c.motion(path[i], path[j]))
      path.erase(path.begin() + static_cast<std::ptrdiff_t>(i + 1),
                 path.begin() + static_cast<std::ptrdiff_t>(j));
  }
  std::vector<Eigen::VectorXd> out{path.front()};
  std::size_t i = 0;
  while (i + 1 < path.size()) {
    std::size_t next = i + 1;
    for (std::size_t j = path.size() - 1; j > i + 1 && Clock::now() < deadline; --j)
      if (c.motion(path[i], path[j])) {
        next = j;
        break;
      }
    out.push_back(path[next]);
    i = next;
  }
  path = std::move(out);
}

// A path of the group's values and how it was found.
struct Found {
  std::vector<Eigen::VectorXd> path;
  bool direct = false;
  std::string used;  // Plan::planner
};

// OMPL's search from `from` to `goal` into `path`; a failure to report, or
// none.
std::optional<PlanResult> search(Request& r, GroupSpace& space, const Eigen::VectorXd& from,
                                 const Eigen::VectorXd& goal, const PlannerOptions& o,
                                 std::vector<Eigen::VectorXd>& path) {
  const auto n = from.size();
  const auto plan_deadline = r.plan_deadline;
  // The space and its information are made once per group (their set-up
  // samples the space and costs about a millisecond); this request's
  // checker answers their validity checks while it plans.
  const ob::SpaceInformationPtr& si = space.si;
  struct Use {
    GroupChecker** slot;
    ~Use() { *slot = nullptr; }
  } use{space.slot.get()};
  *use.slot = r.checker.get();
  ob::ScopedState<ob::RealVectorStateSpace> s(si->getStateSpace()), g(si->getStateSpace());
  for (Eigen::Index i = 0; i < n; ++i) {
    s[static_cast<unsigned>(i)] = from[i];
    g[static_cast<unsigned>(i)] = goal[i];
  }
  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  pdef->setStartAndGoalStates(s, g);
  ob::Planner& planner = space.planner_for(o, r.allocate, pdef);
  if (Clock::now() >= plan_deadline) return out_of_time(r, o);
  const ob::PlannerTerminationCondition ptc(
      [plan_deadline] { return Clock::now() >= plan_deadline; });
  const ob::PlannerStatus status = planner.solve(ptc);
  if (status != ob::PlannerStatus::EXACT_SOLUTION) {
    if (Clock::now() >= plan_deadline)
      return fail(r, PlanStatus::kTimeout,
                  o.planner + " found no path for " + r.group->name +
                      " within the time budget of " + fmt(o.time_budget) + " s");
    return fail(r, PlanStatus::kNoPath,
                o.planner + " gave up without a path for " + r.group->name + " (" +
                    status.asString() + ")");
  }
  const auto& geo = *pdef->getSolutionPath()->as<og::PathGeometric>();
  for (std::size_t k = 0; k < geo.getStateCount(); ++k) {
    const double* x =
        geo.getState(static_cast<unsigned>(k))->as<ob::RealVectorStateSpace::StateType>()->values;
    path.emplace_back(Eigen::Map<const Eigen::VectorXd>(x, n));
  }
  return std::nullopt;
}

// Finds a path with the request's motion checks: the straight line, else
// OMPL and the shortcuts. A failure to report, or none.
std::optional<PlanResult> find(Request& r, GroupSpace& space, const Eigen::VectorXd& from,
                               const Eigen::VectorXd& goal, const PlannerOptions& o, Found& found) {
  found = Found{{}, false, o.planner};
  if (o.try_direct && r.checker->motion(from, goal)) {
    found.path = {from, goal};
    found.direct = true;
    found.used = "direct";
    return std::nullopt;
  }
  if (auto failure = search(r, space, from, goal, o, found.path)) return failure;
  if (o.simplify) shortcut(found.path, *r.checker, r.plan_deadline, o.seed);
  return std::nullopt;
}

// The found path timed into a Plan to `goal`.
PlanResult finish(const Request& r, const Eigen::VectorXd& goal, Found found,
                  const PlannerOptions& o) {
  const RobotModel& m = *r.model;
  const std::vector<int>& vars = r.group->variables;
  const auto n = static_cast<Eigen::Index>(vars.size());
  Plan plan;
  plan.group = r.group->name;
  std::vector<std::string> names;
  Eigen::VectorXd vmax(n), amax(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const int v = vars[static_cast<std::size_t>(i)];
    names.push_back(m.variable_joint(v).name);
    vmax[i] = m.max_velocity()[v];
    amax[i] = m.max_acceleration()[v];
  }
  plan.trajectory = time_parameterise(names, found.path, vmax, amax, o.timing);
  plan.path = std::move(found.path);
  plan.goal_state = r.start;
  for (Eigen::Index i = 0; i < n; ++i) plan.goal_state[vars[static_cast<std::size_t>(i)]] = goal[i];
  plan.direct = found.direct;
  plan.planner = found.used;
  plan.planning_time = seconds_since(r.t0);
  if (Clock::now() >
      r.deadline)  // cannot happen unless the machine stalled: say so rather than pretend
    return fail(r, PlanStatus::kTimeout,
                "the path for " + r.group->name + " was finished after the time budget of " +
                    fmt(o.time_budget) + " s");
  return PlanResult::ok(std::move(plan));
}

PlanResult plan_in(Request& r, GroupSpace& space, const Eigen::VectorXd& goal,
                   const PlannerOptions& o) {
  const std::vector<int>& vars = r.group->variables;
  const auto n = static_cast<Eigen::Index>(vars.size());
  Eigen::VectorXd from(n);
  for (Eigen::Index i = 0; i < n; ++i) from[i] = r.start[vars[static_cast<std::size_t>(i)]];
  if (Clock::now() >= r.plan_deadline) return out_of_time(r, o);
  Found found;
  // With certify, every motion the planner and the shortcuts checked is
  // certified; the final path is checked once more segment by segment
  // (certified() remembers what it passed, so that costs nothing for the
  // motions already checked) for lazy planners, which need not check every
  // motion they keep. If a segment fails, the search runs again.
  for (;;) {
    if (auto failure = find(r, space, from, goal, o, found)) return std::move(*failure);
    if (!o.certify) break;
    bool certified = true;
    for (std::size_t k = 0; k + 1 < found.path.size() && certified; ++k)
      certified = r.checker->certified(found.path[k], found.path[k + 1]);
    if (certified) break;
    if (Clock::now() >= r.plan_deadline) return out_of_time(r, o);
  }
  return finish(r, goal, std::move(found), o);
}

void check_goal(const RobotModel& m, const Group& g, const Eigen::VectorXd& goal) {
  if (goal.size() != static_cast<Eigen::Index>(g.variables.size()))
    bad(ErrorKind::kBadState, "goal", std::to_string(goal.size()) + " values",
        "group " + g.name + " has " + std::to_string(g.variables.size()) + " joints");
  for (Eigen::Index i = 0; i < goal.size(); ++i) {
    const int v = g.variables[static_cast<std::size_t>(i)];
    const std::string field = "goal[" + m.variable_joint(v).name + "]";
    if (!std::isfinite(goal[i])) bad(ErrorKind::kBadState, field, fmt(goal[i]), "must be finite");
    if (goal[i] < m.lower()[v] - 1e-9 || goal[i] > m.upper()[v] + 1e-9)
      bad(ErrorKind::kGoalOutsideLimits, field, fmt(goal[i]),
          "outside the joint limits [" + fmt(m.lower()[v]) + ", " + fmt(m.upper()[v]) + "] rad");
  }
}

}  // namespace

struct MotionPlanner::Impl {
  explicit Impl(const RobotModel& model) : robot(model) {}
  RobotCollisionModel robot;  // the checkers' robot part, for every request
  std::map<std::string, GroupSpace> spaces;
  // The group's space; an unknown group is the model's PlanningError.
  GroupSpace& space(const std::string& group) {
    static_cast<void>(robot.model().group(group));
    return spaces.at(group);
  }
};

MotionPlanner::MotionPlanner(const RobotModel& model)
    : model_(&model), impl_(std::make_unique<Impl>(model)) {
  // OMPL's informational output would go to stdout on every request.
  ompl::msg::setLogLevel(ompl::msg::LOG_ERROR);
  // Each group's default planner is made here rather than in its first
  // request's budget (and so are the one-time costs of a first use: code,
  // allocators).
  PlannerOptions defaults;
  const Allocator& allocate = allocators().at(defaults.planner);
  for (const auto& [name, g] : model.groups()) {
    GroupSpace& space = impl_->spaces[name] = motion_detail::make_space(model, g);
    static_cast<void>(
        space.planner_for(defaults, allocate, std::make_shared<ob::ProblemDefinition>(space.si)));
  }
}

MotionPlanner::~MotionPlanner() = default;
MotionPlanner::MotionPlanner(MotionPlanner&&) noexcept = default;
MotionPlanner& MotionPlanner::operator=(MotionPlanner&&) noexcept = default;

std::vector<std::string> MotionPlanner::planner_names() {
  std::vector<std::string> names;
  for (const auto& [n, a] : allocators()) names.push_back(n);
  return names;
}

PlanResult MotionPlanner::plan(const Scene& scene, const std::string& group,
                               const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                               const PlannerOptions& o) {
  const auto t0 = Clock::now();
  check_goal(*model_, model_->group(group), goal);
  GroupSpace& space = impl_->space(group);
  Request r = prepare(t0, impl_->robot, scene, group, space, start, o);
  // The start was checked in full: what the goal changes, the restricted
  // checker sees.
  const auto cs = r.checker->contacts(goal);
  if (!cs.empty())
    bad(ErrorKind::kGoalInCollision, "goal", "", "the goal state is in collision: " + describe(cs));
  return plan_in(r, space, goal, o);
}

PlanResult MotionPlanner::plan_to_pose(const Scene& scene, const std::string& group,
                                       const Eigen::VectorXd& start,
                                       const Eigen::Isometry3d& target, const PlannerOptions& o) {
  const auto t0 = Clock::now();
  GroupSpace& space = impl_->space(group);
  Request r = prepare(t0, impl_->robot, scene, group, space, start, o);
  if (r.group->tip_link < 0)
    bad(ErrorKind::kBadRequest, "group", group, "a pose goal needs a group that is one chain");
  IkOptions ik;
  ik.seed = o.seed;
  ik.deadline = r.plan_deadline;
  GroupChecker* c = r.checker.get();
  const std::vector<int>& vars = r.group->variables;
  ik.accept = [c, &vars](const Eigen::VectorXd& full) {
    Eigen::VectorXd g(static_cast<Eigen::Index>(vars.size()));
    for (std::size_t i = 0; i < vars.size(); ++i) g[static_cast<Eigen::Index>(i)] = full[vars[i]];
    return c->valid(g);
  };
  const auto sol = solve_ik(*model_, *r.group, target, start, ik);
  if (!sol) {
    const PlanStatus s =
        sol.error().status == IkStatus::kTimeout ? PlanStatus::kTimeout : PlanStatus::kNoIkSolution;
    return fail(r, s, sol.error().message);
  }
  Eigen::VectorXd goal(static_cast<Eigen::Index>(vars.size()));
  for (std::size_t i = 0; i < vars.size(); ++i)
    goal[static_cast<Eigen::Index>(i)] = sol.value()[vars[i]];
  return plan_in(r, space, goal, o);
}

}  // namespace pbd::planning
