#pragma once

// Private to pbd::planning::collision: the FCL world of one checker. A body
// is one collision primitive (a link's, a held object's, the table's, a
// scene object's) or the octomap, with the link it moves with, its sphere
// cover (robot bodies, sphere_cover.hpp), its bounding sphere and, for a
// fixed body, its world AABB; its FCL object is made only once FCL is asked
// about it. The bounds here are what the spheres and face planes say about
// two bodies without FCL. Frames: the robot's root frame unless named; m.

#include <fcl/narrowphase/collision_object.h>

#include <Eigen/Geometry>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "pbd/planning/collision/scene.hpp"
#include "pbd/planning/robot/robot_model.hpp"
#include "sphere_cover.hpp"

namespace pbd::planning::collision_detail {

enum class BodyKind { kLink, kAttached, kObject, kTable, kOctomap };

/// One collision primitive (or the octomap) with the link it moves with.
struct Body {
  BodyKind kind = BodyKind::kLink;
  std::string name;    ///< for contacts: "link right_link5", "object cup", ...
  std::string object;  ///< scene object name (kObject, kAttached)
  int link = -1;       ///< robot link it moves with; -1: fixed in the world
  /// The shape frame in the link frame, or the world pose of a fixed body.
  Eigen::Isometry3d offset = Eigen::Isometry3d::Identity();
  /// Primitives: made when FCL is first asked (sync_fcl()).
  std::unique_ptr<fcl::CollisionObjectd> fcl;
  bool primitive = false;  ///< `shape` holds its geometry (all but the octomap)
  Shape shape;
  /// Bounding sphere about the shape origin (m) and its centre.
  double radius = std::numeric_limits<double>::infinity();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  /// World AABB (fixed bodies).
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
  std::vector<int> touch_links;          ///< kAttached
  std::shared_ptr<const Spheres> cover;  ///< robot bodies, shape frame (shared by copies)
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();      ///< of the shape
  Eigen::Isometry3d to_shape = Eigen::Isometry3d::Identity();  ///< root -> shape frame (fixed)
  /// A moving body's pose is found only once a query looks past its
  /// bounding sphere: until then `pose` is stale and is `*node * in_node`.
  const Eigen::Isometry3d* node = nullptr;
  Eigen::Isometry3d in_node = Eigen::Isometry3d::Identity();
  bool pose_stale = false;
  bool fcl_stale = false;  ///< `fcl` not yet moved to `pose`
  bool fixed = true;       ///< not moved by the current query's variables: culled by lo/hi
  [[nodiscard]] bool robot() const noexcept {
    return kind == BodyKind::kLink || kind == BodyKind::kAttached;
  }
};

/// Whether the world AABBs of two fixed bodies are apart (then they cannot touch).
inline bool boxes_apart(const Body& a, const Body& b) {
  return (a.lo.array() > b.hi.array()).any() || (b.lo.array() > a.hi.array()).any();
}

/// Moves a robot body to `pose` (of its shape); its FCL object follows only
/// when FCL is asked about it.
inline void pose_body(Body& b, const Eigen::Isometry3d& pose) {
  b.pose = pose;
  b.centre = b.pose.translation();
  b.pose_stale = false;
  b.fcl_stale = true;
}

/// The body's pose, once a query needs more than its bounding sphere.
inline Body& with_pose(Body& b) {
  if (b.pose_stale) pose_body(b, *b.node * b.in_node);
  return b;
}

/// Makes or moves the body's FCL object to its pose. A primitive's FCL
/// object is made when FCL is first asked about it: most bodies of a checker
/// are settled by their spheres and face planes on every query, and a
/// checker is made (and its robot part copied) per request.
void sync_fcl(Body& b);

/// Fixed from now on at `pose`: culled by its world AABB, measured exactly
/// as a primitive.
void set_fixed(Body& b, const Eigen::Isometry3d& pose);

/// A primitive body moving with `link` (-1: fixed at `offset` in the world);
/// robot bodies get their sphere cover.
[[nodiscard]] Body make_body(BodyKind kind, std::string name, int link, const Shape& shape,
                             const Eigen::Isometry3d& offset);

/// A copy of robot link body `b` with the same sphere cover; its own FCL
/// object (and geometry: FCL's objects update their geometry's bounds) is
/// made if FCL is asked about it.
[[nodiscard]] Body copy_body(const Body& b);

/// One body per collision primitive of the robot's links, links in order.
[[nodiscard]] std::vector<Body> make_link_bodies(const RobotModel& model);

/// The scene's bodies (held objects, table, objects, octomap) after `bodies`.
void add_scene_bodies(const Scene& scene, std::vector<Body>& bodies);

/// Whether a pair is ever checked (before allowances and restrictions): not
/// two world bodies, not two of one link, not the SRDF's disabled link
/// pairs, not a held object and the links it may touch.
[[nodiscard]] bool pair_checked(const RobotModel& model, const Body& a, const Body& b);

/// Distance between two bodies (FCL's GJK), m; <= 0 (-1) when they touch.
[[nodiscard]] double exact_distance(Body& a, Body& b);

/// Whether FCL finds the two bodies in contact.
[[nodiscard]] bool narrow_phase(Body& a, Body& b);

/// How deep (m) a sphere centre inside its own body must be inside another
/// body for the two to be in contact without asking FCL: well beyond FCL's
/// own tolerances, so that both always agree.
constexpr double kDeep = 1e-5;

/// What the spheres of a moving body say about it and another body.
struct Fine {
  double lower;  ///< lower bound on the distance, m
  bool deep;     ///< a point of the body is inside the other: certain contact
};

/// The spheres of moving body `m` (posed) against primitive `s` (`to_shape`:
/// root frame -> shape frame): each centre's exact signed distance to the
/// shape, less its radius; the least. A centre that lies in m's own shape
/// and inside `s` proves contact.
[[nodiscard]] Fine spheres_to_shape(const Body& m, const Shape& s,
                                    const Eigen::Isometry3d& to_shape);

/// A lower bound on the distance (m) between moving body `m` and fixed
/// primitive `f` from planes that hold f on one side (its faces, and for a
/// cylinder the tangent plane facing m): how far all of m lies beyond the
/// best of them. Exact where the nearest points are on a face (a held cup
/// over the table), where the sphere cover overhangs most.
[[nodiscard]] double plane_bound(const Body& m, const Body& f);

}  // namespace pbd::planning::collision_detail
