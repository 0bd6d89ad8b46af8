#pragma once

// Private to pbd::planning::motion: state and motion validity for one group
// of one request, on a full-state scratch vector, answered by the request's
// restricted CollisionChecker. A motion (a straight joint-space line) is
// certified (time_to_contact stretches that cover it) or checked at discrete
// points; certified motions are remembered, and so are those that failed.

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <unordered_set>
#include <vector>

#include "pbd/planning/collision/collision.hpp"
#include "pbd/planning/collision/scene.hpp"
#include "pbd/planning/robot/robot_model.hpp"

namespace pbd::planning::motion_detail {

using Clock = std::chrono::steady_clock;

/// For each variable of `vars`: the farthest any link primitive it moves can
/// be from its axis, in any state (m per rad; m per m for a prismatic
/// joint): a joint step of dq moves no point further than lever * |dq|. The
/// same on every request, so set up once per group (GroupSpace::link_levers).
[[nodiscard]] Eigen::VectorXd link_lever_arms(const RobotModel& m, const std::vector<int>& vars);

/// The links' levers `links` (link_lever_arms()) raised by the objects the
/// scene's robot holds.
[[nodiscard]] Eigen::VectorXd lever_arms(const RobotModel& m, const Scene& scene,
                                         const std::vector<int>& vars, Eigen::VectorXd links);

/// State and motion validity for one group, on a full-state scratch vector.
/// States and motions are in the group's variables (Group::variables order).
class GroupChecker {
 public:
  /// `link_levers`: link_lever_arms() of `vars`; `start`: the full state
  /// the other joints keep; `max_displacement` (m): the spacing of discrete
  /// checks; `certify`: certified motions; past `deadline` every state is
  /// invalid.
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

  /// Whether the group values `values` are collision-free. Past the
  /// deadline every state is invalid: whatever the planner is in the middle
  /// of (one long motion check, a rewiring round) ends at once.
  bool valid(const double* values) {
    if (Clock::now() >= deadline_) return false;
    // Some OMPL planners (PRM) check states from two threads; the scratch
    // state and the collision checker are not theirs to share.
    const std::lock_guard lock(mutex_);
    for (std::size_t i = 0; i < vars_.size(); ++i) state_[vars_[i]] = values[i];
    return !checker_->in_collision(state_);
  }
  bool valid(const Eigen::VectorXd& g) { return valid(g.data()); }

  /// The straight line a -> b (a valid): certified, or discrete checks only.
  bool motion(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    return certify_ ? certified(a, b) : discrete(a, b);
  }
  [[nodiscard]] bool certifies() const { return certify_; }

  /// Discrete check of the straight line a -> b (a valid): `b`, then
  /// interior points coarse to fine (bisection order, so that a blocked
  /// motion fails early), spaced so that no point of the robot moves more
  /// than the step between two of them. A thin obstacle or a corner can
  /// slip between two checks.
  bool discrete(const Eigen::VectorXd& a, const Eigen::VectorXd& b);

  /// Certified check of the straight line a -> b (a valid), remembered
  /// (certify_line()).
  bool certified(const Eigen::VectorXd& a, const Eigen::VectorXd& b);

  /// The colliding pairs at the group values `g` (input checks: no deadline).
  std::vector<Contact> contacts(const Eigen::VectorXd& g) {
    const std::lock_guard lock(mutex_);
    for (std::size_t i = 0; i < vars_.size(); ++i)
      state_[vars_[i]] = g[static_cast<Eigen::Index>(i)];
    return checker_->contacts(state_);
  }

  /// The collision checker, for the next request of the group (CheckerCache).
  std::unique_ptr<CollisionChecker> release_checker() { return std::move(checker_); }

  /// Number of pieces so that no point moves more than the step in any one.
  [[nodiscard]] int segments(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
    return std::max(1, static_cast<int>(std::ceil(lever_.dot((b - a).cwiseAbs()) / step_)));
  }

 private:
  // Ends measured before, with the rates they were measured for (group
  // values) and time_to_contact's stretch.
  struct End {
    Eigen::VectorXd q, rate;
    double t = 0;
  };
  static constexpr std::size_t kEnds = 4;
  struct Span {
    double s0, s1, t0, t1;  // stretch of the line parameter, time_to_contact at its ends
  };

  bool certify_line(const Eigen::VectorXd& a, const Eigen::VectorXd& b);
  [[nodiscard]] double recall(const Eigen::VectorXd& q) const;
  void remember(const Eigen::VectorXd& q, double t);
  static std::uint64_t motion_key(const Eigen::VectorXd& a, const Eigen::VectorXd& b);

  // CollisionChecker::time_to_contact at the group values `g` for the
  // joint rates in rate_; below any contact threshold past the deadline.
  double time_to_contact(const Eigen::VectorXd& g, double enough) {
    if (Clock::now() >= deadline_) return 0;
    const std::lock_guard lock(mutex_);
    for (std::size_t i = 0; i < vars_.size(); ++i)
      state_[vars_[i]] = g[static_cast<Eigen::Index>(i)];
    return checker_->time_to_contact(state_, rate_, enough);
  }

  std::vector<int> vars_;
  Eigen::VectorXd state_;
  Eigen::VectorXd lever_;
  double step_;
  bool certify_;
  Eigen::VectorXd rate_;                      // full state: b - a of the motion certified
  std::vector<Span> spans_;                   // certified()'s work list, kept to save allocations
  std::unordered_set<std::uint64_t> passed_;  // motion_key() of every motion certified
  std::unordered_set<std::uint64_t> failed_;  // and of every one that was not
  std::vector<End> ends_;                     // the last kEnds ends certify_line() measured
  std::size_t next_end_ = 0;
  std::unique_ptr<CollisionChecker> checker_;
  Clock::time_point deadline_;
  std::mutex mutex_, line_mutex_;
};

}  // namespace pbd::planning::motion_detail
