#include "pbd/planning/collision.hpp"

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "pbd/planning/error.hpp"
#include "pbd/planning/kinematics.hpp"

namespace pbd::planning {

std::string to_string(const Contact& c) { return c.first + " and " + c.second; }

namespace {

enum class BodyKind { kLink, kAttached, kObject, kTable, kOctomap };

// One collision primitive (or the octomap) with the link it moves with.
struct Body {
  BodyKind kind = BodyKind::kLink;
  std::string name;         // for contacts: "link right_link5", "object cup", ...
  std::string object;       // scene object name (kObject, kAttached)
  int link = -1;            // robot link it moves with; -1: fixed in the world
  Eigen::Isometry3d offset = Eigen::Isometry3d::Identity();  // in the link frame, or the world pose
  std::unique_ptr<fcl::CollisionObjectd> fcl;
  double radius = std::numeric_limits<double>::infinity();   // bounding sphere about the shape origin
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();          // of the sphere, root frame
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();  // world AABB (fixed bodies)
  std::vector<int> touch_links;                              // kAttached
  // A tighter cover than the one bounding sphere for long shapes: spheres
  // of radius `piece_radius` at these points of the shape frame (and, for
  // a moving body, where they are now).
  std::vector<Eigen::Vector3d> pieces, piece_centres;
  double piece_radius = 0;
  bool fixed = true;  // not moved by the current query's variables: culled by lo/hi
  [[nodiscard]] bool robot() const noexcept { return kind == BodyKind::kLink || kind == BodyKind::kAttached; }
};

std::shared_ptr<fcl::CollisionGeometryd> make_geometry(const Shape& s) {
  switch (s.type) {
    case Shape::Type::kBox: return std::make_shared<fcl::Boxd>(s.size.x(), s.size.y(), s.size.z());
    case Shape::Type::kCylinder: return std::make_shared<fcl::Cylinderd>(s.size.x(), s.size.y());
    case Shape::Type::kSphere: return std::make_shared<fcl::Sphered>(s.size.x());
  }
  return nullptr;
}

// Spheres covering a shape: a long box or cylinder is cut along its long
// axis into pieces about as long as they are wide, each in the sphere
// through its corners.
void cover(const Shape& s, std::vector<Eigen::Vector3d>& centres, double& radius) {
  centres.clear();
  Eigen::Vector3d h = s.half_extents();
  int axis = 2;
  if (s.type == Shape::Type::kBox) h.maxCoeff(&axis);
  Eigen::Vector3d across = h;
  across[axis] = 0;
  const double width = std::max(across.maxCoeff(), 1e-6);
  const int k = s.type == Shape::Type::kSphere ? 1 : std::max(1, static_cast<int>(std::ceil(h[axis] / width)));
  Eigen::Vector3d piece = h;
  piece[axis] = h[axis] / k;
  radius = s.type == Shape::Type::kSphere ? s.size.x()
           : s.type == Shape::Type::kCylinder ? std::hypot(s.size.x(), piece[axis])
                                             : piece.norm();
  for (int i = 0; i < k; ++i) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    c[axis] = -h[axis] + (2 * i + 1) * piece[axis];
    centres.push_back(c);
  }
}

Body make_body(BodyKind kind, std::string name, int link, const Shape& shape, const Eigen::Isometry3d& offset) {
  Body b;
  cover(shape, b.pieces, b.piece_radius);
  b.piece_centres = b.pieces;
  b.kind = kind;
  b.name = std::move(name);
  b.link = link;
  b.offset = offset;
  b.fixed = link < 0;
  b.radius = shape.bounding_radius();
  b.fcl = std::make_unique<fcl::CollisionObjectd>(make_geometry(shape), fcl::Transform3d(offset));
  return b;
}

void set_fixed(Body& b) {
  b.fcl->setTransform(fcl::Transform3d(b.offset));
  b.fcl->computeAABB();
  b.lo = b.fcl->getAABB().min_;
  b.hi = b.fcl->getAABB().max_;
  b.centre = b.offset.translation();
}

std::vector<Body> make_bodies(const RobotModel& model, const Scene& scene) {
  std::vector<Body> bodies;
  for (std::size_t l = 0; l < model.links().size(); ++l)
    for (const auto& g : model.links()[l].collision)
      bodies.push_back(make_body(BodyKind::kLink, "link " + model.links()[l].name, static_cast<int>(l), g.shape, g.origin));
  for (const auto& a : scene.attached()) {
    Body b = make_body(BodyKind::kAttached, "attached " + a.object.name, a.link, a.object.shape, a.object.pose);
    b.object = a.object.name;
    b.touch_links = a.touch_links;
    bodies.push_back(std::move(b));
  }
  if (scene.table()) {
    const Table& t = *scene.table();
    Body b = make_body(BodyKind::kTable, "table", -1, Shape::box(t.size.x(), t.size.y(), t.thickness),
                       t.pose * Eigen::Translation3d(0, 0, -t.thickness / 2));
    set_fixed(b);
    bodies.push_back(std::move(b));
  }
  for (const auto& o : scene.objects()) {
    Body b = make_body(BodyKind::kObject, "object " + o.name, -1, o.shape, o.pose);
    b.object = o.name;
    set_fixed(b);
    bodies.push_back(std::move(b));
  }
  if (scene.octomap()) {
    Body b;
    b.kind = BodyKind::kOctomap;
    b.name = "octomap";
    b.fcl = std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::OcTreed>(scene.octomap()), fcl::Transform3d::Identity());
    set_fixed(b);
    bodies.push_back(std::move(b));
  }
  return bodies;
}

// Whether a pair is ever checked (before allowances and restrictions).
bool pair_checked(const RobotModel& model, const Body& a, const Body& b) {
  if (!a.robot() && !b.robot()) return false;  // the world does not collide with itself
  if (a.robot() && b.robot()) {
    if (a.link == b.link) return false;
    if (a.kind == BodyKind::kLink && b.kind == BodyKind::kLink) return !model.collision_disabled(a.link, b.link);
    const Body& held = a.kind == BodyKind::kAttached ? a : b;
    const Body& other = a.kind == BodyKind::kAttached ? b : a;
    return other.kind == BodyKind::kAttached ||
           std::find(held.touch_links.begin(), held.touch_links.end(), other.link) == held.touch_links.end();
  }
  return true;
}

// Distance between two bodies (FCL's GJK), <= 0 when they touch.
double exact_distance(const Body& a, const Body& b) {
  fcl::DistanceRequestd request;
  fcl::DistanceResultd result;
  const double d = fcl::distance(a.fcl.get(), b.fcl.get(), request, result);
  return d <= 0 ? -1.0 : d;
}

bool narrow_phase(const Body& a, const Body& b) {
  fcl::CollisionRequestd request;  // one contact, no contact details
  fcl::CollisionResultd result;
  fcl::collide(a.fcl.get(), b.fcl.get(), request, result);
  return result.isCollision();
}

void pose_body(Body& b, const LinkPoses& poses) {
  const Eigen::Isometry3d t = poses[static_cast<std::size_t>(b.link)] * b.offset;
  b.fcl->setTransform(fcl::Transform3d(t));
  b.centre = t.translation();
  for (std::size_t i = 0; i < b.pieces.size(); ++i) b.piece_centres[i] = t * b.pieces[i];
}

// Squared distance from a point to a box.
double squared_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return (lo - p).cwiseMax(p - hi).cwiseMax(0).squaredNorm();
}

}  // namespace

struct CollisionChecker::Impl {
  const RobotModel* model = nullptr;
  std::vector<Body> bodies;
  std::vector<std::pair<int, int>> all_pairs;  // every pair ever checked
  std::vector<std::pair<int, int>> pairs;      // the pairs checked now
  std::vector<int> moving;                     // bodies posed per query
  std::vector<std::pair<int, int>> allowed;
  LinkPoses poses;
  std::size_t calls = 0;

  bool is_allowed(int i, int j) const {
    return std::find(allowed.begin(), allowed.end(), std::make_pair(std::min(i, j), std::max(i, j))) != allowed.end();
  }

  void reset_pairs() {
    pairs.clear();
    for (const auto& p : all_pairs)
      if (!is_allowed(p.first, p.second)) pairs.push_back(p);
    moving.clear();
    for (std::size_t i = 0; i < bodies.size(); ++i) {
      bodies[i].fixed = bodies[i].link < 0;
      if (!bodies[i].fixed) moving.push_back(static_cast<int>(i));
    }
  }

  // Bounding-volume test: false when the pair cannot touch.
  bool may_touch(const Body& a, const Body& b) const { return bound(a, b, 0) <= 0; }

  // Lower bound on the distance between two bodies from their bounding
  // spheres (moving) and boxes (fixed); -inf for two fixed bodies. The
  // finer sphere covers are looked at only when the one sphere gives less
  // than `need`.
  double bound(const Body& a, const Body& b, double need) const {
    const bool fa = a.fixed, fb = b.fixed;
    if (fa && fb) return -std::numeric_limits<double>::infinity();
    if (!fa && !fb) {
      const double coarse = (a.centre - b.centre).norm() - a.radius - b.radius;
      if (coarse > need || (a.pieces.size() == 1 && b.pieces.size() == 1)) return coarse;
      double fine = std::numeric_limits<double>::infinity();
      for (const auto& ca : a.piece_centres)
        for (const auto& cb : b.piece_centres) fine = std::min(fine, (ca - cb).norm());
      return std::max(coarse, fine - a.piece_radius - b.piece_radius);
    }
    const Body& m = fa ? b : a;
    const Body& f = fa ? a : b;
    const double coarse = std::sqrt(squared_distance(m.centre, f.lo, f.hi)) - m.radius;
    if (coarse > need || m.pieces.size() == 1) return coarse;
    double fine = std::numeric_limits<double>::infinity();
    for (const auto& c : m.piece_centres) fine = std::min(fine, squared_distance(c, f.lo, f.hi));
    return std::max(coarse, std::sqrt(fine) - m.piece_radius);
  }

  void pose(const Eigen::VectorXd& q) {
    forward_kinematics(*model, q, poses);
    for (const int i : moving) pose_body(bodies[static_cast<std::size_t>(i)], poses);
  }

  template <class F>
  void scan(F&& on_contact) {
    for (const auto& [i, j] : pairs) {
      const Body& a = bodies[static_cast<std::size_t>(i)];
      const Body& b = bodies[static_cast<std::size_t>(j)];
      if (!may_touch(a, b)) continue;
      ++calls;
      if (narrow_phase(a, b) && !on_contact(a, b)) return;
    }
  }
};

CollisionChecker::CollisionChecker(const RobotModel& model, const Scene& scene) : impl_(std::make_unique<Impl>()) {
  impl_->model = &model;
  impl_->bodies = make_bodies(model, scene);
  const auto n = static_cast<int>(impl_->bodies.size());
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if (pair_checked(model, impl_->bodies[static_cast<std::size_t>(i)], impl_->bodies[static_cast<std::size_t>(j)]))
        impl_->all_pairs.emplace_back(i, j);
  impl_->reset_pairs();
}

CollisionChecker::~CollisionChecker() = default;
CollisionChecker::CollisionChecker(CollisionChecker&&) noexcept = default;
CollisionChecker& CollisionChecker::operator=(CollisionChecker&&) noexcept = default;

void CollisionChecker::allow_contact(const std::string& object, const std::vector<int>& links) {
  bool found = false;
  for (std::size_t i = 0; i < impl_->bodies.size(); ++i) {
    if (impl_->bodies[i].object != object) continue;
    found = true;
    for (std::size_t j = 0; j < impl_->bodies.size(); ++j)
      if (impl_->bodies[j].kind == BodyKind::kLink &&
          std::find(links.begin(), links.end(), impl_->bodies[j].link) != links.end())
        impl_->allowed.emplace_back(std::min(i, j), std::max(i, j));
  }
  if (!found) throw PlanningError(ErrorKind::kUnknownObject, "allow_contact.object", object, "no object of that name in the scene");
  impl_->reset_pairs();
}

void CollisionChecker::restrict_to(const std::vector<int>& variables, const Eigen::VectorXd& q) {
  impl_->reset_pairs();
  if (variables.empty()) return;
  const RobotModel& m = *impl_->model;
  // A link moves when a joint on its path from the root is one of `variables`.
  std::vector<bool> link_moves(m.links().size(), false);
  for (std::size_t l = 1; l < m.links().size(); ++l) {
    const Joint& j = m.joints()[static_cast<std::size_t>(m.links()[l].parent_joint)];
    link_moves[l] = link_moves[static_cast<std::size_t>(j.parent_link)] ||
                    (j.variable >= 0 && std::find(variables.begin(), variables.end(), j.variable) != variables.end());
  }
  impl_->pose(q);
  std::vector<bool> moves(impl_->bodies.size(), false);
  impl_->moving.clear();
  for (std::size_t i = 0; i < impl_->bodies.size(); ++i) {
    Body& b = impl_->bodies[i];
    if (b.link >= 0 && link_moves[static_cast<std::size_t>(b.link)]) {
      moves[i] = true;
      impl_->moving.push_back(static_cast<int>(i));
    }
  }
  std::vector<std::pair<int, int>> kept;
  for (const auto& p : impl_->pairs)
    if (moves[static_cast<std::size_t>(p.first)] || moves[static_cast<std::size_t>(p.second)]) kept.push_back(p);
  impl_->pairs = std::move(kept);
  // Robot bodies that stay put are culled as fixed boxes from now on.
  for (std::size_t i = 0; i < impl_->bodies.size(); ++i) {
    Body& b = impl_->bodies[i];
    if (b.link < 0 || moves[i]) continue;
    b.fixed = true;
    b.fcl->computeAABB();
    b.lo = b.fcl->getAABB().min_;
    b.hi = b.fcl->getAABB().max_;
  }
}

bool CollisionChecker::in_collision(const Eigen::VectorXd& q) {
  impl_->pose(q);
  bool hit = false;
  impl_->scan([&](const Body&, const Body&) {
    hit = true;
    return false;
  });
  return hit;
}

std::vector<Contact> CollisionChecker::contacts(const Eigen::VectorXd& q, std::size_t max) {
  impl_->pose(q);
  std::vector<Contact> out;
  impl_->scan([&](const Body& a, const Body& b) {
    out.push_back({a.name, b.name});
    return out.size() < max;
  });
  return out;
}

double CollisionChecker::clearance(const Eigen::VectorXd& q, double enough) {
  impl_->pose(q);
  double c = enough;
  for (const auto& [i, j] : impl_->pairs) {
    const Body& a = impl_->bodies[static_cast<std::size_t>(i)];
    const Body& b = impl_->bodies[static_cast<std::size_t>(j)];
    // Two moving bodies close at up to twice the speed of either.
    const double share = !a.fixed && !b.fixed ? 0.5 : 1.0;
    if (impl_->bound(a, b, c / share) * share >= c) continue;
    ++impl_->calls;
    const double d = exact_distance(a, b);
    if (d <= 0) return d;
    c = std::min(c, d * share);
  }
  return c;
}

std::size_t CollisionChecker::narrow_phase_calls() const noexcept { return impl_->calls; }

namespace reference {

struct CollisionChecker::Impl {
  const RobotModel* model = nullptr;
  std::vector<Body> bodies;
  fcl::DynamicAABBTreeCollisionManagerd robot, world;
  LinkPoses poses;

  struct Query {
    const RobotModel* model;
    std::vector<Contact>* contacts;
    std::size_t max;
  };

  static bool callback(fcl::CollisionObjectd* o1, fcl::CollisionObjectd* o2, void* data) {
    auto* q = static_cast<Query*>(data);
    const Body& a = *static_cast<const Body*>(o1->getUserData());
    const Body& b = *static_cast<const Body*>(o2->getUserData());
    if (!pair_checked(*q->model, a, b)) return false;
    fcl::CollisionRequestd request;
    fcl::CollisionResultd result;
    fcl::collide(o1, o2, request, result);
    if (result.isCollision()) q->contacts->push_back({a.name, b.name});
    return q->contacts->size() >= q->max;  // true stops the manager
  }

  std::vector<Contact> run(const Eigen::VectorXd& q, std::size_t max) {
    forward_kinematics(*model, q, poses);
    for (auto& b : bodies)
      if (b.link >= 0) {
        pose_body(b, poses);
        b.fcl->computeAABB();
      }
    robot.update();
    std::vector<Contact> contacts;
    Query query{model, &contacts, max};
    robot.collide(&query, &callback);
    if (contacts.size() < max) robot.collide(&world, &query, &callback);
    return contacts;
  }
};

CollisionChecker::CollisionChecker(const RobotModel& model, const Scene& scene) : impl_(std::make_unique<Impl>()) {
  impl_->model = &model;
  impl_->bodies = make_bodies(model, scene);
  for (auto& b : impl_->bodies) {
    b.fcl->setUserData(&b);
    (b.robot() ? impl_->robot : impl_->world).registerObject(b.fcl.get());
  }
  impl_->robot.setup();
  impl_->world.setup();
}

CollisionChecker::~CollisionChecker() = default;
CollisionChecker::CollisionChecker(CollisionChecker&&) noexcept = default;
CollisionChecker& CollisionChecker::operator=(CollisionChecker&&) noexcept = default;

bool CollisionChecker::in_collision(const Eigen::VectorXd& q) { return !impl_->run(q, 1).empty(); }

std::vector<Contact> CollisionChecker::contacts(const Eigen::VectorXd& q, std::size_t max) { return impl_->run(q, max); }

}  // namespace reference
}  // namespace pbd::planning
