#include "group_checker.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <queue>

#include "pbd/planning/robot/kinematics.hpp"

namespace pbd::planning::motion_detail {
namespace {

// Certified motion checks: robot motion under this counts as contact (m),
// and distances are measured only up to kEnough (m) of robot motion, which
// bounds the stretch of a motion one measured state can clear. Larger
// clears free space with fewer states but measures more pairs per state;
// 0.3 m took about a third less time over planning_bench than 0.1 m.
constexpr double kContact = 1e-4;
constexpr double kEnough = 0.30;

// Takes into `r` (per variable of `vars`) one body on `link` within
// `extent` of its origin.
void raise_levers(const RobotModel& m, const std::vector<int>& vars, int link, double extent,
                  Eigen::VectorXd& r) {
  for (const auto& [v, lever] : joint_levers(m, link, extent))
    if (const auto it = std::find(vars.begin(), vars.end(), v); it != vars.end()) {
      const auto i = static_cast<Eigen::Index>(it - vars.begin());
      r[i] = std::max(r[i], lever);
    }
}

}  // namespace

Eigen::VectorXd link_lever_arms(const RobotModel& m, const std::vector<int>& vars) {
  Eigen::VectorXd r = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(vars.size()));
  for (std::size_t l = 0; l < m.links().size(); ++l)
    for (const auto& g : m.links()[l].collision)
      raise_levers(m, vars, static_cast<int>(l),
                   g.origin.translation().norm() + g.shape.bounding_radius(), r);
  return r;
}

Eigen::VectorXd lever_arms(const RobotModel& m, const Scene& scene, const std::vector<int>& vars,
                           Eigen::VectorXd links) {
  for (const auto& a : scene.attached())
    raise_levers(m, vars, a.link,
                 a.object.pose.translation().norm() + a.object.shape.bounding_radius(), links);
  return links;
}

bool GroupChecker::discrete(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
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

bool GroupChecker::certified(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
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

// By bisection on stretches of the line parameter s in [0, 1]. From a
// state, no two bodies can touch within the stretch
// CollisionChecker::time_to_contact gives for the line's joint rates; so
// [s0, s1] is free when those stretches t0, t1 at its ends cover it:
// s1 - s0 <= t0 + t1. Stretches that are not are halved, coarse to fine (a
// blocked motion fails early); a stretch under kContact of robot motion is
// taken as contact. Exact up to kContact: distances are the sphere model's
// (or face planes') where those show 4 mm or more, FCL's nearer.
bool GroupChecker::certify_line(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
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

// The stretch a remembered end `q` gives for the current rates, or -1.
// The bound holds for the line through q along its rates, either way, so
// for rates k times the remembered ones (or -k times) the stretch is the
// remembered one over k. Taken only when the lines agree to 1e-9 (as
// RRTConnect's steps towards one target do up to rounding): k is the
// largest ratio, and the rest of the difference moves a point by under
// 1e-9 of the chain bound, a nanometre over the 0.3 m a state clears at
// most, far within kContact.
double GroupChecker::recall(const Eigen::VectorXd& q) const {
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

void GroupChecker::remember(const Eigen::VectorXd& q, double t) {
  if (ends_.size() < kEnds) ends_.emplace_back();
  End& e = ends_[next_end_];
  next_end_ = (next_end_ + 1) % kEnds;
  e.q = q;
  e.rate.resize(static_cast<Eigen::Index>(vars_.size()));
  for (std::size_t i = 0; i < vars_.size(); ++i)
    e.rate[static_cast<Eigen::Index>(i)] = rate_[vars_[i]];
  e.t = t;
}

// A hash of the motion's end values (FNV-1a over their bits).
std::uint64_t GroupChecker::motion_key(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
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

}  // namespace pbd::planning::motion_detail
