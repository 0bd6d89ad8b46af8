#include "pbd/planning/motion/planner.hpp"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/est/BiEST.h>
#include <ompl/geometric/planners/est/EST.h>
#include <ompl/geometric/planners/fmt/BFMT.h>
#include <ompl/geometric/planners/fmt/FMT.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/kpiece/BKPIECE1.h>
#include <ompl/geometric/planners/kpiece/KPIECE1.h>
#include <ompl/geometric/planners/kpiece/LBKPIECE1.h>
#include <ompl/geometric/planners/pdst/PDST.h>
#include <ompl/geometric/planners/prm/LazyPRM.h>
#include <ompl/geometric/planners/prm/LazyPRMstar.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/prm/PRMstar.h>
#include <ompl/geometric/planners/rrt/BiTRRT.h>
#include <ompl/geometric/planners/rrt/InformedRRTstar.h>
#include <ompl/geometric/planners/rrt/LBTRRT.h>
#include <ompl/geometric/planners/rrt/LazyRRT.h>
#include <ompl/geometric/planners/rrt/RRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/geometric/planners/rrt/TRRT.h>
#include <ompl/geometric/planners/sbl/SBL.h>
#include <ompl/geometric/planners/stride/STRIDE.h>
#include <ompl/util/Console.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <queue>
#include <random>
#include <sstream>
#include <unordered_set>

#include "pbd/planning/collision/collision.hpp"
#include "pbd/planning/error/error.hpp"
#include "pbd/planning/robot/kinematics.hpp"

namespace pbd::planning {

namespace ob = ompl::base;
namespace og = ompl::geometric;
using Clock = std::chrono::steady_clock;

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

using Allocator = std::function<ob::PlannerPtr(const ob::SpaceInformationPtr&)>;

const std::map<std::string, Allocator>& allocators() {
  static const std::map<std::string, Allocator> kAllocators = [] {
    std::map<std::string, Allocator> t;
    auto add = [&t]<class P>(const char* name, P*) {
      t[name] = [](const ob::SpaceInformationPtr& si) { return std::make_shared<P>(si); };
    };
    add("RRTConnect", static_cast<og::RRTConnect*>(nullptr));
    add("RRT", static_cast<og::RRT*>(nullptr));
    add("RRTstar", static_cast<og::RRTstar*>(nullptr));
    add("InformedRRTstar", static_cast<og::InformedRRTstar*>(nullptr));
    add("LazyRRT", static_cast<og::LazyRRT*>(nullptr));
    add("TRRT", static_cast<og::TRRT*>(nullptr));
    add("BiTRRT", static_cast<og::BiTRRT*>(nullptr));
    add("LBTRRT", static_cast<og::LBTRRT*>(nullptr));
    add("PRM", static_cast<og::PRM*>(nullptr));
    add("PRMstar", static_cast<og::PRMstar*>(nullptr));
    add("LazyPRM", static_cast<og::LazyPRM*>(nullptr));
    add("LazyPRMstar", static_cast<og::LazyPRMstar*>(nullptr));
    add("KPIECE1", static_cast<og::KPIECE1*>(nullptr));
    add("BKPIECE1", static_cast<og::BKPIECE1*>(nullptr));
    add("LBKPIECE1", static_cast<og::LBKPIECE1*>(nullptr));
    add("EST", static_cast<og::EST*>(nullptr));
    add("BiEST", static_cast<og::BiEST*>(nullptr));
    add("SBL", static_cast<og::SBL*>(nullptr));
    add("STRIDE", static_cast<og::STRIDE*>(nullptr));
    add("PDST", static_cast<og::PDST*>(nullptr));
    add("FMT", static_cast<og::FMT*>(nullptr));
    add("BFMT", static_cast<og::BFMT*>(nullptr));
    add("BITstar", static_cast<og::BITstar*>(nullptr));
    return t;
  }();
  return kAllocators;
}

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// For each variable of the group: the farthest any body it moves (links
// below it and objects they hold) can be from its axis, in any state: a
// joint step of dq moves no point further than lever * |dq|.
// raise_levers() takes in one body on `link` within `extent` of its origin.
void raise_levers(const RobotModel& m, const std::vector<int>& vars, int link, double extent,
                  Eigen::VectorXd& r) {
  for (const auto& [v, lever] : joint_levers(m, link, extent))
    if (const auto it = std::find(vars.begin(), vars.end(), v); it != vars.end()) {
      const auto i = static_cast<Eigen::Index>(it - vars.begin());
      r[i] = std::max(r[i], lever);
    }
}

// The robot's link primitives' levers: the same on every request, so set up
// once per group (GroupSpace::link_levers).
Eigen::VectorXd link_lever_arms(const RobotModel& m, const std::vector<int>& vars) {
  Eigen::VectorXd r = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(vars.size()));
  for (std::size_t l = 0; l < m.links().size(); ++l)
    for (const auto& g : m.links()[l].collision)
      raise_levers(m, vars, static_cast<int>(l),
                   g.origin.translation().norm() + g.shape.bounding_radius(), r);
  return r;
}

// The links' levers `links` (link_lever_arms()) and the objects the scene's
// robot holds.
Eigen::VectorXd lever_arms(const RobotModel& m, const Scene& scene, const std::vector<int>& vars,
                           Eigen::VectorXd links) {
  for (const auto& a : scene.attached())
    raise_levers(m, vars, a.link,
                 a.object.pose.translation().norm() + a.object.shape.bounding_radius(), links);
  return links;
}

// Certified motion checks: robot motion under this counts as contact (m),
// and distances are measured only up to kEnough (m) of robot motion, which
// bounds the stretch of a motion one measured state can clear. Larger
// clears free space with fewer states but measures more pairs per state;
// 0.3 m took about a third less time over planning_bench than 0.1 m.
constexpr double kContact = 1e-4;
constexpr double kEnough = 0.30;

// State and motion validity for one group, on a full-state scratch vector.
class GroupChecker {
 public:
  GroupChecker(const RobotModel& m, const Scene& scene, const std::vector<int>& vars,
               const Eigen::VectorXd& link_levers, const Eigen::VectorXd& start,
               double max_displacement, bool certify, std::unique_ptr<CollisionChecker> checker,
               Clock::time_point deadline)
      : vars_(vars),
        state_(start),
        lever_(lever_arms(m, scene, vars, link_levers)),
        step_(max_displacement),
        certify_(certify),
        rate_(Eigen::VectorXd::Zero(start.size())),
        checker_(std::move(checker)),
        deadline_(deadline) {}

  // Past the deadline every state is invalid: whatever the planner is in the
  // middle of (one long motion check, a rewiring round) ends at once.
  bool valid(const double* values) {
    if (Clock::now() >= deadline_) return false;
    // Some OMPL planners (PRM) check states from two threads; the scratch
    // state and the collision checker are not theirs to share.
    const std::lock_guard lock(mutex_);
    for (std::size_t i = 0; i < vars_.size(); ++i) state_[vars_[i]] = values[i];
    return !checker_->in_collision(state_);
  }
  bool valid(const Eigen::VectorXd& g) { return valid(g.data()); }

  // The straight line a -> b (a valid): certified, or discrete checks only.
  bool motion(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    return certify_ ? certified(a, b) : discrete(a, b);
  }
  [[nodiscard]] bool certifies() const { return certify_; }

  // Discrete check of the straight line a -> b (a valid): `b`, then
  // interior points coarse to fine (bisection order, so that a blocked
  // motion fails early), spaced so that no point of the robot moves more
  // than the step between two of them. A thin obstacle or a corner can
  // slip between two checks.
  bool discrete(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    if (!valid(b)) return false;
    const int n = segments(a, b);
    if (n < 2) return true;
    std::queue<std::pair<int, int>> q;
    q.emplace(0, n);
    Eigen::VectorXd p(a.size());
    while (!q.empty()) {
      const auto [lo, hi] = q.front();
      q.pop();
      const int mid = (lo + hi) / 2;
      p = a + (b - a) * (static_cast<double>(mid) / n);
      if (!valid(p)) return false;
      if (mid - lo > 1) q.emplace(lo, mid);
      if (hi - mid > 1) q.emplace(mid, hi);
    }
    return true;
  }

  // Certified check of the straight line a -> b (a valid), by bisection
  // on stretches of the line parameter s in [0, 1]. From a state, no two
  // bodies can touch within the stretch CollisionChecker::time_to_contact
  // gives for the line's joint rates; so [s0, s1] is free when those
  // stretches t0, t1 at its ends cover it: s1 - s0 <= t0 + t1. Stretches
  // that are not are halved, coarse to fine (a blocked motion fails early);
  // a stretch under kContact of robot motion is taken as contact. Exact up
  // to kContact: distances are the sphere model's (or face planes') where
  // those show 4 mm or more, FCL's nearer.
  bool certified(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    // The work list, the rates and the memory of passed motions are shared
    // (see valid() on threads).
    const std::lock_guard lock(line_mutex_);
    const std::uint64_t key = motion_key(a, b);
    if (passed_.count(key)) return true;
    // A motion that failed fails again: the shortcuts' random picks and
    // their greedy pass ask about the same few pairs of waypoints again
    // and again (on planning_bench, most of their certifications were of
    // motions that had already failed).
    if (failed_.count(key)) return false;
    const bool ok = certify_line(a, b);
    (ok ? passed_ : failed_).insert(key);
    return ok;
  }

  bool certify_line(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    const double L = lever_.dot((b - a).cwiseAbs());  // most any point moves per unit of s
    if (L <= 0) return valid(b);
    const double contact = kContact / L,
                 most = kEnough / L;  // the most one state may clear either way
    for (std::size_t i = 0; i < vars_.size(); ++i)
      rate_[vars_[i]] = b[static_cast<Eigen::Index>(i)] - a[static_cast<Eigen::Index>(i)];
    Eigen::VectorXd p(a.size());
    auto at = [&](double s, double need) {
      p = a + (b - a) * s;
      return time_to_contact(p, std::min(need, most));
    };
    // The ends were checked and may touch an obstacle (a hand at the
    // object it grasps): step off them by kContact. An end measured for
    // an earlier motion in (nearly) the same direction, as RRTConnect's
    // steps towards one target are, is not measured again.
    auto end = [&](double s) {
      const Eigen::VectorXd& q = s > 0 ? b : a;
      double t = recall(q);
      if (!(t >= 0)) {
        t = at(s, 0.5);
        remember(q, t);
      }
      return t > 0 ? std::max(t, contact) : t;
    };
    const double tb = end(1);
    if (tb < contact) return false;
    const double ta = end(0);
    if (ta < contact) return false;
    spans_.clear();
    spans_.push_back({0, 1, ta, tb});
    for (std::size_t k = 0; k < spans_.size(); ++k) {
      const Span sp = spans_[k];
      if (sp.s1 - sp.s0 <= sp.t0 + sp.t1) continue;
      // The part the ends leave uncovered takes at least n states, each
      // clearing at most `most` either way: cut into n equal pieces, the
      // middle piece's centre is looked at first (coarse to fine: a
      // blocked motion fails early), asked to clear its piece (a
      // contact's worth more, for rounding). Where every state clears all
      // it is asked, the pieces' centres are where the rest go, n states
      // in all; the plain middle of the uncovered part (a state clearing
      // `most` leaves a gap on each side) took up to twice as many.
      const double lo = sp.s0 + sp.t0, hi = sp.s1 - sp.t1;
      const double n = std::max(1.0, std::ceil((hi - lo) / (2 * (most - contact))));
      const double piece = (hi - lo) / n, mid = lo + (std::floor(n / 2) + 0.5) * piece;
      const double t = at(mid, piece / 2 + contact);
      if (t < contact) return false;
      spans_.push_back({sp.s0, mid, sp.t0, t});
      spans_.push_back({mid, sp.s1, t, sp.t1});
    }
    return true;
  }

  // Ends measured before, with the rates they were measured for (group
  // values) and time_to_contact's stretch.
  struct End {
    Eigen::VectorXd q, rate;
    double t = 0;
  };
  static constexpr std::size_t kEnds = 4;

  // The stretch a remembered end `q` gives for the current rates, or -1.
  // The bound holds for the line through q along its rates, either way, so
  // for rates k times the remembered ones (or -k times) the stretch is the
  // remembered one over k. Taken only when the lines agree to 1e-9 (as
  // RRTConnect's steps towards one target do up to rounding): k is the
  // largest ratio, and the rest of the difference moves a point by under
  // 1e-9 of the chain bound, a nanometre over the 0.3 m a state clears at
  // most, far within kContact.
  double recall(const Eigen::VectorXd& q) const {
    for (const End& e : ends_) {
      if (e.q.size() != q.size() || e.q != q) continue;
      double most = 0, least = std::numeric_limits<double>::infinity(), sign = 0;
      bool same = true;
      for (std::size_t i = 0; i < vars_.size() && same; ++i) {
        const double now = rate_[vars_[i]], then = e.rate[static_cast<Eigen::Index>(i)];
        if (then == 0) {
          same = now == 0;
          continue;
        }
        const double k = now / then;
        if (sign == 0) sign = k > 0 ? 1 : -1;
        same = k * sign > 0;
        most = std::max(most, k * sign);
        least = std::min(least, k * sign);
      }
      if (!same || !(most > 0) || least < (1 - 1e-9) * most) continue;
      return e.t <= 0 ? e.t : e.t / most;
    }
    return -1;
  }
  void remember(const Eigen::VectorXd& q, double t) {
    if (ends_.size() < kEnds) ends_.emplace_back();
    End& e = ends_[next_end_];
    next_end_ = (next_end_ + 1) % kEnds;
    e.q = q;
    e.rate.resize(static_cast<Eigen::Index>(vars_.size()));
    for (std::size_t i = 0; i < vars_.size(); ++i)
      e.rate[static_cast<Eigen::Index>(i)] = rate_[vars_[i]];
    e.t = t;
  }

  /// The colliding pairs at the group values `g` (input checks: no deadline).
  std::vector<Contact> contacts(const Eigen::VectorXd& g) {
    const std::lock_guard lock(mutex_);
    for (std::size_t i = 0; i < vars_.size(); ++i)
      state_[vars_[i]] = g[static_cast<Eigen::Index>(i)];
    return checker_->contacts(state_);
  }

  // CollisionChecker::time_to_contact at the group values `g` for the
  // joint rates in rate_; below any contact threshold past the deadline.
  double time_to_contact(const Eigen::VectorXd& g, double enough) {
    if (Clock::now() >= deadline_) return 0;
    const std::lock_guard lock(mutex_);
    for (std::size_t i = 0; i < vars_.size(); ++i)
      state_[vars_[i]] = g[static_cast<Eigen::Index>(i)];
    return checker_->time_to_contact(state_, rate_, enough);
  }

  // The collision checker, for the next request of the group (CheckerCache).
  std::unique_ptr<CollisionChecker> release_checker() { return std::move(checker_); }

  // Number of pieces so that no point moves more than the step in any one.
  [[nodiscard]] int segments(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
    return std::max(1, static_cast<int>(std::ceil(lever_.dot((b - a).cwiseAbs()) / step_)));
  }

 private:
  std::vector<int> vars_;
  Eigen::VectorXd state_;
  Eigen::VectorXd lever_;
  double step_;
  bool certify_;
  struct Span {
    double s0, s1, t0, t1;  // stretch of the line parameter, time_to_contact at its ends
  };
  Eigen::VectorXd rate_;                      // full state: b - a of the motion certified
  std::vector<Span> spans_;                   // certified()'s work list, kept to save allocations
  std::unordered_set<std::uint64_t> passed_;  // motion_key() of every motion certified
  std::unordered_set<std::uint64_t> failed_;  // and of every one that was not
  std::vector<End> ends_;                     // the last kEnds ends certify_line() measured
  std::size_t next_end_ = 0;

  // A hash of the motion's end values (FNV-1a over their bits).
  static std::uint64_t motion_key(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    std::uint64_t h = 1469598103934665603ull;
    auto mix = [&h](const Eigen::VectorXd& v) {
      for (Eigen::Index i = 0; i < v.size(); ++i) {
        std::uint64_t bits;
        std::memcpy(&bits, &v[i], sizeof bits);
        h = (h ^ bits) * 1099511628211ull;
      }
    };
    mix(a);
    mix(b);
    return h;
  }
  std::unique_ptr<CollisionChecker> checker_;
  Clock::time_point deadline_;
  std::mutex mutex_, line_mutex_;
};

// The checker of the request being planned, for the validity checks a
// group's space information was set up with once (setting new ones would
// make OMPL set the space up again on every request, a tenth of a
// millisecond).
using CheckerSlot = std::shared_ptr<GroupChecker*>;

class Validator : public ob::MotionValidator {
 public:
  Validator(const ob::SpaceInformationPtr& si, CheckerSlot c, int n)
      : ob::MotionValidator(si), slot_(std::move(c)), n_(n) {}
  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const Eigen::VectorXd a = vec(s1), b = vec(s2);
    const bool ok = (*slot_)->motion(a, b);
    if (ok)
      ++valid_;
    else
      ++invalid_;
    return ok;
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last) const override {
    // Only some planners (LazyRRT's relatives) ask where a motion stops;
    // report the last valid point at the check spacing (a motion all of
    // whose points pass is then certified, if the checker certifies).
    GroupChecker* c = *slot_;
    const Eigen::VectorXd a = vec(s1), b = vec(s2);
    const int n = c->segments(a, b);
    for (int k = 1; k <= n; ++k) {
      const Eigen::VectorXd next = a + (b - a) * (static_cast<double>(k) / n);
      if (!c->valid(next)) {
        if (last.first)
          si_->getStateSpace()->interpolate(s1, s2, static_cast<double>(k - 1) / n, last.first);
        last.second = static_cast<double>(k - 1) / n;
        ++invalid_;
        return false;
      }
    }
    if (c->certifies() && !c->certified(a, b)) {
      // Blocked between two checks: the start is the last point known good.
      if (last.first) si_->copyState(last.first, s1);
      last.second = 0;
      ++invalid_;
      return false;
    }
    ++valid_;
    return true;
  }

 private:
  [[nodiscard]] Eigen::VectorXd vec(const ob::State* s) const {
    return Eigen::Map<const Eigen::VectorXd>(s->as<ob::RealVectorStateSpace::StateType>()->values,
                                             n_);
  }
  CheckerSlot slot_;
  Eigen::Index n_;
};

[[noreturn]] void bad(ErrorKind k, const std::string& field, const std::string& value,
                      const std::string& why) {
  throw PlanningError(k, field, value, why);
}

std::string describe(const std::vector<Contact>& cs) {
  std::string s;
  for (std::size_t i = 0; i < cs.size(); ++i) s += (i ? "; " : "") + to_string(cs[i]);
  return s;
}

std::string fmt(double v) {
  std::ostringstream o;
  o.precision(4);
  o << v;
  return o.str();
}

bool same_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return a.matrix() == b.matrix();
}
bool same_object(const SceneObject& a, const SceneObject& b) {
  return a.name == b.name && a.shape.type == b.shape.type && a.shape.size == b.shape.size &&
         same_pose(a.pose, b.pose);
}

// Whether two scenes give the same collision bodies: the same table, objects
// and held objects (in the same order), and the same octomap (by identity:
// the checker reads the map it was given).
bool same_scene(const Scene& a, const Scene& b) {
  if (a.table().has_value() != b.table().has_value()) return false;
  if (a.table() &&
      (!same_pose(a.table()->pose, b.table()->pose) || a.table()->size != b.table()->size ||
       a.table()->thickness != b.table()->thickness))
    return false;
  if (a.objects().size() != b.objects().size() || a.attached().size() != b.attached().size() ||
      a.octomap() != b.octomap())
    return false;
  for (std::size_t i = 0; i < a.objects().size(); ++i)
    if (!same_object(a.objects()[i], b.objects()[i])) return false;
  for (std::size_t i = 0; i < a.attached().size(); ++i) {
    const AttachedObject &x = a.attached()[i], &y = b.attached()[i];
    if (!same_object(x.object, y.object) || x.link != y.link || x.touch_links != y.touch_links)
      return false;
  }
  return true;
}

// The restricted collision checker of a group's last request, with what it
// was made from. A request that has all of it equal takes the checker
// instead of making one and compiling it again (about a sixth of a short
// plan's time): the grasp fallbacks and a task's motions plan many goals
// from one start in one scene. The checker's bodies, pairs, joint chain
// and levers are a function of the robot (the planner's), the group, the
// scene, the allowed contacts and the start's values of the joints outside
// the group (what stays put, and where the group's chain hangs); the
// group's own start values only pose it, and every request checks its own
// start and goal against it. Queries leave nothing behind in a checker that
// a later answer depends on (poses and FCL objects follow every query).
struct CheckerCache {
  std::unique_ptr<CollisionChecker> checker;  // null: none yet, or lent to a request
  Scene scene;
  std::vector<AllowedContact> allowed;
  Eigen::VectorXd start;  // full state; only the variables outside the group count

  [[nodiscard]] bool matches(const Scene& s, const std::vector<AllowedContact>& a,
                             const Eigen::VectorXd& q, const std::vector<int>& others) const {
    if (!checker || a.size() != allowed.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (a[i].object != allowed[i].object || a[i].links != allowed[i].links) return false;
    for (const int v : others)
      if (q[v] != start[v]) return false;
    return same_scene(s, scene);
  }
};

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

// A group's OMPL space information, set up once with validity checks that
// ask the checker in `slot`, its cached collision checker, and the OMPL
// planner of its last request (with the name and range it was made for):
// an OMPL planner is made for one space information and cleared between
// problems, as SimpleSetup does; making and setting one up (its parameters,
// nearest-neighbour structures, random generator) per request cost about
// 5 % of a short plan. It keeps the last search's tree until the next one.
struct GroupSpace {
  ob::SpaceInformationPtr si;
  Eigen::VectorXd link_levers;  // link_lever_arms() of the group's variables
  std::vector<int> others;      // the variables outside the group
  CheckerSlot slot = std::make_shared<GroupChecker*>(nullptr);
  CheckerCache cache;
  ob::PlannerPtr planner;
  std::string planner_name;
  double range = 0;

  // The planner `o` asks for, cleared, for the problem `pdef`.
  ob::Planner& planner_for(const PlannerOptions& o, const Allocator& allocate,
                           const ob::ProblemDefinitionPtr& pdef) {
    if (!planner || planner_name != o.planner || range != o.range) {
      planner = allocate(si);
      if (o.range > 0 && planner->params().hasParam("range"))
        planner->params().setParam("range", fmt(o.range));
      planner_name = o.planner;
      range = o.range;
    } else {
      planner->clear();
    }
    planner->setProblemDefinition(pdef);
    if (!planner->isSetup()) planner->setup();
    return *planner;
  }
};

GroupSpace make_space(const RobotModel& m, const Group& g) {
  const auto n = static_cast<unsigned>(g.variables.size());
  auto space = std::make_shared<ob::RealVectorStateSpace>(n);
  ob::RealVectorBounds bounds(n);
  for (unsigned i = 0; i < n; ++i) {
    bounds.setLow(i, m.lower()[g.variables[i]]);
    bounds.setHigh(i, m.upper()[g.variables[i]]);
  }
  space->setBounds(bounds);
  GroupSpace gs;
  gs.si = std::make_shared<ob::SpaceInformation>(space);
  gs.link_levers = link_lever_arms(m, g.variables);
  for (int v = 0; v < m.variable_count(); ++v)
    if (std::find(g.variables.begin(), g.variables.end(), v) == g.variables.end())
      gs.others.push_back(v);
  gs.si->setStateValidityChecker([slot = gs.slot](const ob::State* s) {
    return (*slot)->valid(s->as<ob::RealVectorStateSpace::StateType>()->values);
  });
  gs.si->setMotionValidator(std::make_shared<Validator>(gs.si, gs.slot, static_cast<int>(n)));
  gs.si->setup();
  return gs;
}

Request prepare(Clock::time_point t0, const RobotCollisionModel& robot, const Scene& scene,
                const std::string& group, GroupSpace& space, const Eigen::VectorXd& start,
                const PlannerOptions& o) {
  const RobotModel& m = robot.model();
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
    cs = checker->restrict_to(r.group->variables, start);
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
  r.cache = &cache;
  return r;
}

PlanResult fail(const Request& r, PlanStatus s, const std::string& why) {
  return PlanResult::fail(PlanFailure{s, why, seconds_since(r.t0)});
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

PlanResult plan_in(Request& r, GroupSpace& space, const Eigen::VectorXd& goal,
                   const PlannerOptions& o) {
  const RobotModel& m = *r.model;
  const std::vector<int>& vars = r.group->variables;
  const auto n = static_cast<Eigen::Index>(vars.size());
  Eigen::VectorXd from(n);
  for (Eigen::Index i = 0; i < n; ++i) from[i] = r.start[vars[static_cast<std::size_t>(i)]];
  const auto plan_deadline = r.plan_deadline;

  auto out_of_time = [&] {
    return fail(r, PlanStatus::kTimeout,
                "the time budget of " + fmt(o.time_budget) + " s ran out before " + r.group->name +
                    " could be planned");
  };
  if (Clock::now() >= plan_deadline) return out_of_time();
  std::vector<Eigen::VectorXd> path;
  bool direct = false;
  std::string used = o.planner;
  // Finds a path with discrete motion checks; a failure to report, or none.
  auto find = [&]() -> std::optional<PlanResult> {
    path.clear();
    direct = false;
    used = o.planner;
    if (o.try_direct && r.checker->motion(from, goal)) {
      path = {from, goal};
      direct = true;
      used = "direct";
      return std::nullopt;
    }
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
    if (Clock::now() >= plan_deadline) return out_of_time();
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
    if (o.simplify) shortcut(path, *r.checker, plan_deadline, o.seed);
    return std::nullopt;
  };
  // With certify, every motion the planner and the shortcuts checked is
  // certified; the final path is checked once more segment by segment
  // (certified() remembers what it passed, so that costs nothing for the
  // motions already checked) for lazy planners, which need not check every
  // motion they keep. If a segment fails, the search runs again.
  for (;;) {
    if (auto failure = find()) return std::move(*failure);
    if (!o.certify) break;
    bool certified = true;
    for (std::size_t k = 0; k + 1 < path.size() && certified; ++k)
      certified = r.checker->certified(path[k], path[k + 1]);
    if (certified) break;
    if (Clock::now() >= plan_deadline) return out_of_time();
  }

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
  plan.trajectory = time_parameterise(names, path, vmax, amax, o.timing);
  plan.path = std::move(path);
  plan.goal_state = r.start;
  for (Eigen::Index i = 0; i < n; ++i) plan.goal_state[vars[static_cast<std::size_t>(i)]] = goal[i];
  plan.direct = direct;
  plan.planner = used;
  plan.planning_time = seconds_since(r.t0);
  if (Clock::now() >
      r.deadline)  // cannot happen unless the machine stalled: say so rather than pretend
    return fail(r, PlanStatus::kTimeout,
                "the path for " + r.group->name + " was finished after the time budget of " +
                    fmt(o.time_budget) + " s");
  return PlanResult::ok(std::move(plan));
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
    GroupSpace& space = impl_->spaces[name] = make_space(model, g);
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
