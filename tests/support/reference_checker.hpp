#pragma once

// Test support for the planning tests and planning_bench: plain FCL as the
// reference the planner's checker is cross-checked against and the
// benchmark's baseline checks with. Built from the public robot model and
// scene only (a body per link primitive, per held object, the table slab
// below its top surface, the scene's objects, the octomap), so that it
// shares none of pbd::planning::collision's sphere model or culling: a
// mistake there shows as a disagreement. Not thread-safe: one per thread.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "pbd/planning/collision/collision.hpp"
#include "pbd/planning/collision/scene.hpp"
#include "pbd/planning/robot/robot_model.hpp"

namespace pbd::planning::reference {

/// Plain FCL: every body's transform updated on each query, a
/// DynamicAABBTreeCollisionManager for the robot (self-collision, the SRDF's
/// disabled pairs, pairs of one link and a held object's touch links
/// filtered in the callback) and one for the world. Contacts are named as
/// pbd::planning::CollisionChecker names them ("link <name>", "attached
/// <object>", "object <name>", "table", "octomap").
class CollisionChecker {
 public:
  /// Copies what it needs from the scene; `model` must outlive the checker.
  CollisionChecker(const RobotModel& model, const Scene& scene);
  ~CollisionChecker();
  CollisionChecker(CollisionChecker&&) noexcept;
  CollisionChecker& operator=(CollisionChecker&&) noexcept;
  CollisionChecker(const CollisionChecker&) = delete;
  CollisionChecker& operator=(const CollisionChecker&) = delete;

  /// True when the full state `q` is in collision.
  [[nodiscard]] bool in_collision(const Eigen::VectorXd& q);
  /// The colliding pairs at `q`, at most `max` of them.
  [[nodiscard]] std::vector<Contact> contacts(const Eigen::VectorXd& q, std::size_t max = 8);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Whether a whole path is collision-free in `scene` (group joints from the
/// path's points, in Group::variables order; the others from `state`),
/// checked with the reference checker at the path's points and between
/// them every `max_displacement` metres of robot motion (bounded by each
/// joint's lever arm: the farthest any body it moves can be from its axis).
[[nodiscard]] bool trajectory_collision_free(const RobotModel& model, const Scene& scene,
                                             const std::string& group, const Eigen::VectorXd& state,
                                             const std::vector<Eigen::VectorXd>& path,
                                             double max_displacement = 0.005);

}  // namespace pbd::planning::reference
