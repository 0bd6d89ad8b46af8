#pragma once

// Private to pbd::planning::motion: the restricted collision checker of a
// group's last request, kept for the next request that would compile the
// same one.

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "pbd/planning/collision/collision.hpp"
#include "pbd/planning/collision/scene.hpp"
#include "pbd/planning/motion/planner.hpp"

namespace pbd::planning::motion_detail {

/// Whether two scenes give the same collision bodies: the same table,
/// objects and held objects (in the same order), and the same octomap (by
/// identity: the checker reads the map it was given).
[[nodiscard]] bool same_scene(const Scene& a, const Scene& b);

/// The restricted collision checker of a group's last request, with what it
/// was made from. A request that has all of it equal takes the checker
/// instead of making one and compiling it again (about a sixth of a short
/// plan's time): the grasp fallbacks and a task's motions plan many goals
/// from one start in one scene. The checker's bodies, pairs, joint chain
/// and levers are a function of the robot (the planner's), the group, the
/// scene, the allowed contacts and the start's values of the joints outside
/// the group (what stays put, and where the group's chain hangs); the
/// group's own start values only pose it, and every request checks its own
/// start and goal against it. Queries leave nothing behind in a checker that
/// a later answer depends on (poses and FCL objects follow every query).
struct CheckerCache {
  std::unique_ptr<CollisionChecker> checker;  ///< null: none yet, or lent to a request
  Scene scene;
  std::vector<AllowedContact> allowed;
  Eigen::VectorXd start;  ///< full state; only the variables outside the group count

  /// Whether a request in scene `s` with allowed contacts `a` from the full
  /// state `q` (`others`: the variables outside the group) may take the
  /// checker.
  [[nodiscard]] bool matches(const Scene& s, const std::vector<AllowedContact>& a,
                             const Eigen::VectorXd& q, const std::vector<int>& others) const;
};

}  // namespace pbd::planning::motion_detail
