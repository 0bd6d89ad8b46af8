#pragma once

// Collision checking with FCL: the robot against itself (minus the SRDF's
// disabled pairs), the table, the scene's objects, objects held in a hand,
// and the octomap (fcl::OcTree). FCL stays behind a pimpl.
//
// CollisionChecker is the planner's: every robot body (link primitive or
// held object) is covered by a few spheres generated from its primitive
// (VAMP-style), whose distances to boxes, cylinders, spheres and each other
// have closed forms; FCL is asked only about the pairs whose spheres cannot
// be told apart, so every answer stays FCL's. restrict_to() drops every pair
// that a planning query cannot change (the other arm, the torso, the table)
// and turns the bodies that stay put into fixed primitives. It is not
// thread-safe: use one per thread. The tests' plain FCL reference checker
// (cross-checks, the benchmark's baseline) is tests/support/reference_checker.hpp.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "pbd/planning/collision/scene.hpp"
#include "pbd/planning/robot/robot_model.hpp"

namespace pbd::planning {

/// Two bodies in contact, named "link <name>", "attached <object>",
/// "object <name>", "table" or "octomap".
struct Contact {
  std::string first, second;
};
/// "first and second".
[[nodiscard]] std::string to_string(const Contact& c);

class CollisionChecker;

/// The robot's part of a CollisionChecker: a body per link primitive with
/// its sphere cover, and the pairs of them that are checked (minus the
/// SRDF's disabled pairs and pairs of bodies no joint moves). The robot
/// does not change between scenes, so a planner builds this once and every
/// checker it makes copies it instead of building it again. `model` must
/// outlive it and every checker made from it.
class RobotCollisionModel {
 public:
  explicit RobotCollisionModel(const RobotModel& model);
  ~RobotCollisionModel();
  RobotCollisionModel(RobotCollisionModel&&) noexcept;
  RobotCollisionModel& operator=(RobotCollisionModel&&) noexcept;
  RobotCollisionModel(const RobotCollisionModel&) = delete;
  RobotCollisionModel& operator=(const RobotCollisionModel&) = delete;

  [[nodiscard]] const RobotModel& model() const noexcept;

 private:
  friend class CollisionChecker;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class CollisionChecker {
 public:
  /// Copies what it needs from both (the scene may change afterwards);
  /// `model` must outlive the checker.
  CollisionChecker(const RobotModel& model, const Scene& scene);
  /// The same, from a robot part built before (cheaper: only the scene's
  /// bodies and their pairs are new). Both throw PlanningError kBadRequest
  /// when the robot's link primitives and the held objects are more than
  /// 65535 bodies (kRobotFile for more than 65535 joint variables).
  CollisionChecker(const RobotCollisionModel& robot, const Scene& scene);
  ~CollisionChecker();
  CollisionChecker(CollisionChecker&&) noexcept;
  CollisionChecker& operator=(CollisionChecker&&) noexcept;
  CollisionChecker(const CollisionChecker&) = delete;
  CollisionChecker& operator=(const CollisionChecker&) = delete;

  /// Ignore contacts between the links and a scene object (a hand closing
  /// on the object it grasps). Throws PlanningError kUnknownObject.
  void allow_contact(const std::string& object, const std::vector<int>& links);

  /// From now on only `variables` change between queries: bodies that no
  /// variable moves stay where `q` puts them, and pairs of two such bodies,
  /// or of two bodies the variables move rigidly together, are no longer
  /// checked. Returns the colliding pairs at `q` among those dropped (at
  /// most `max`): with contacts(q) on the restricted checker, that is the
  /// full check of `q`. An empty list restores full checking (and returns
  /// nothing).
  std::vector<Contact> restrict_to(const std::vector<int>& variables, const Eigen::VectorXd& q,
                                   std::size_t max = 8);

  /// True when state `q` (full state vector, unchecked) is in collision.
  [[nodiscard]] bool in_collision(const Eigen::VectorXd& q);
  /// A lower bound, in metres, on how far any point of a moving body may
  /// move from state `q` before two checked bodies could touch: the
  /// distance between the closest pair, halved for a pair of two moving
  /// bodies (both move). At most `enough`: pairs whose cheap bounding-volume
  /// bound already exceeds it are not measured exactly. <= 0 in collision.
  /// With restrict_to(), "moving" means moved by its variables; without,
  /// every robot body. This is what certified (continuous) motion checks
  /// step by.
  [[nodiscard]] double clearance(const Eigen::VectorXd& q, double enough);
  /// How far along the line q + s rate (either way: s of either sign) no
  /// two checked bodies can touch: `rate` is the change of every variable
  /// (rad or m; full state vector) per unit of s, and the result is a
  /// lower bound on |s| before a contact, at most `enough`; <= 0 in
  /// collision. Finer than clearance() / speed: each body counts only the
  /// joints that move it, and a pair of bodies only the joints that move
  /// one of them and not the other (the others move both rigidly); a
  /// body's motion is also bounded by its velocity along the line (joints
  /// turning against each other cancel) and how fast that can change
  /// within `enough`: against a fixed body in the root frame, against
  /// another moving body in the frame of the joints the two share (each
  /// moved by its own other joints only). For certified (continuous)
  /// motion checks.
  [[nodiscard]] double time_to_contact(const Eigen::VectorXd& q, const Eigen::VectorXd& rate,
                                       double enough);
  /// The sphere model's lower bound, in metres, on the distance between any
  /// two checked bodies at `q` (the octomap counts by its bounding box): > 0
  /// proves `q` collision-free without FCL; <= 0 says nothing. For tests of
  /// the model's conservativeness and diagnostics.
  [[nodiscard]] double sphere_clearance(const Eigen::VectorXd& q);
  /// The colliding pairs at `q`, at most `max` of them.
  [[nodiscard]] std::vector<Contact> contacts(const Eigen::VectorXd& q, std::size_t max = 8);
  /// Number of narrow-phase (FCL) calls since construction.
  [[nodiscard]] std::size_t narrow_phase_calls() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::planning
