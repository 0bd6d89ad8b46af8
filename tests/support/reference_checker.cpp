#include "reference_checker.hpp"

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>

#include "pbd/planning/robot/kinematics.hpp"

namespace pbd::planning::reference {
namespace {

enum class Kind { kLink, kAttached, kWorld };

// One FCL object and what the pair filter needs of it.
struct Body {
  Kind kind = Kind::kWorld;
  std::string name;
  int link = -1;                                             // robot bodies: the link it moves with
  Eigen::Isometry3d offset = Eigen::Isometry3d::Identity();  // in the link frame, or world pose
  std::vector<int> touch_links;                              // kAttached
  std::unique_ptr<fcl::CollisionObjectd> fcl;
  [[nodiscard]] bool robot() const noexcept { return kind != Kind::kWorld; }
};

std::shared_ptr<fcl::CollisionGeometryd> geometry(const Shape& s) {
  switch (s.type) {
    case Shape::Type::kBox:
      return std::make_shared<fcl::Boxd>(s.size.x(), s.size.y(), s.size.z());
    case Shape::Type::kCylinder:
      return std::make_shared<fcl::Cylinderd>(s.size.x(), s.size.y());
    case Shape::Type::kSphere:
      return std::make_shared<fcl::Sphered>(s.size.x());
  }
  return nullptr;
}

Body body(Kind kind, std::string name, int link, const Shape& shape,
          const Eigen::Isometry3d& offset) {
  Body b;
  b.kind = kind;
  b.name = std::move(name);
  b.link = link;
  b.offset = offset;
  b.fcl = std::make_unique<fcl::CollisionObjectd>(geometry(shape), fcl::Transform3d(offset));
  return b;
}

// Robot links first, then held objects, the table, objects, the octomap.
std::vector<Body> bodies_of(const RobotModel& model, const Scene& scene) {
  std::vector<Body> out;
  for (std::size_t l = 0; l < model.links().size(); ++l)
    for (const auto& g : model.links()[l].collision)
      out.push_back(body(Kind::kLink, "link " + model.links()[l].name, static_cast<int>(l), g.shape,
                         g.origin));
  for (const auto& a : scene.attached()) {
    out.push_back(
        body(Kind::kAttached, "attached " + a.object.name, a.link, a.object.shape, a.object.pose));
    out.back().touch_links = a.touch_links;
  }
  if (scene.table()) {
    // Table::pose is its top surface; the slab is below it.
    const Table& t = *scene.table();
    out.push_back(body(Kind::kWorld, "table", -1, Shape::box(t.size.x(), t.size.y(), t.thickness),
                       t.pose * Eigen::Translation3d(0, 0, -t.thickness / 2)));
  }
  for (const auto& o : scene.objects())
    out.push_back(body(Kind::kWorld, "object " + o.name, -1, o.shape, o.pose));
  if (scene.octomap()) {
    Body b;
    b.name = "octomap";
    b.fcl = std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::OcTreed>(scene.octomap()),
                                                    fcl::Transform3d::Identity());
    out.push_back(std::move(b));
  }
  return out;
}

// Whether a pair of bodies is checked: not two world bodies, not two of one
// link, not the SRDF's disabled link pairs, not a held object and a link it
// may touch.
bool checked(const RobotModel& model, const Body& a, const Body& b) {
  if (!a.robot() && !b.robot()) return false;
  if (!a.robot() || !b.robot()) return true;
  if (a.link == b.link) return false;
  if (a.kind == Kind::kLink && b.kind == Kind::kLink)
    return !model.collision_disabled(a.link, b.link);
  const Body& held = a.kind == Kind::kAttached ? a : b;
  const Body& other = a.kind == Kind::kAttached ? b : a;
  return other.kind == Kind::kAttached ||
         std::find(held.touch_links.begin(), held.touch_links.end(), other.link) ==
             held.touch_links.end();
}

// The lever arm of every variable of `vars` over the robot's link
// primitives and the objects the scene's robot holds.
Eigen::VectorXd lever_arms(const RobotModel& m, const Scene& scene, const std::vector<int>& vars) {
  Eigen::VectorXd r = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(vars.size()));
  auto raise = [&](int link, double extent) {
    for (const auto& [v, lever] : joint_levers(m, link, extent))
      if (const auto it = std::find(vars.begin(), vars.end(), v); it != vars.end()) {
        const auto i = static_cast<Eigen::Index>(it - vars.begin());
        r[i] = std::max(r[i], lever);
      }
  };
  for (std::size_t l = 0; l < m.links().size(); ++l)
    for (const auto& g : m.links()[l].collision)
      raise(static_cast<int>(l), g.origin.translation().norm() + g.shape.bounding_radius());
  for (const auto& a : scene.attached())
    raise(a.link, a.object.pose.translation().norm() + a.object.shape.bounding_radius());
  return r;
}

}  // namespace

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
    if (!checked(*q->model, a, b)) return false;
    fcl::CollisionRequestd request;
    fcl::CollisionResultd result;
    fcl::collide(o1, o2, request, result);
    if (result.isCollision()) q->contacts->push_back({a.name, b.name});
    return q->contacts->size() >= q->max;  // true stops the manager
  }

  std::vector<Contact> run(const Eigen::VectorXd& q, std::size_t max) {
    forward_kinematics(*model, q, poses);
    for (auto& b : bodies)
      if (b.robot()) {
        b.fcl->setTransform(fcl::Transform3d(poses[static_cast<std::size_t>(b.link)] * b.offset));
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

CollisionChecker::CollisionChecker(const RobotModel& model, const Scene& scene)
    : impl_(std::make_unique<Impl>()) {
  impl_->model = &model;
  impl_->bodies = bodies_of(model, scene);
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

std::vector<Contact> CollisionChecker::contacts(const Eigen::VectorXd& q, std::size_t max) {
  return impl_->run(q, max);
}

bool trajectory_collision_free(const RobotModel& m, const Scene& scene, const std::string& group,
                               const Eigen::VectorXd& state,
                               const std::vector<Eigen::VectorXd>& path, double max_displacement) {
  const Group& g = m.group(group);
  CollisionChecker c(m, scene);
  const Eigen::VectorXd lever = lever_arms(m, scene, g.variables);
  Eigen::VectorXd q = state;
  auto free = [&](const Eigen::VectorXd& p) {
    for (std::size_t i = 0; i < g.variables.size(); ++i)
      q[g.variables[i]] = p[static_cast<Eigen::Index>(i)];
    return !c.in_collision(q);
  };
  if (path.empty() || !free(path.front())) return path.empty();
  for (std::size_t k = 0; k + 1 < path.size(); ++k) {
    const int n =
        std::max(1, static_cast<int>(std::ceil(lever.dot((path[k + 1] - path[k]).cwiseAbs()) /
                                               max_displacement)));
    for (int s = 1; s <= n; ++s)
      if (!free(path[k] + (path[k + 1] - path[k]) * (static_cast<double>(s) / n))) return false;
  }
  return true;
}

}  // namespace pbd::planning::reference
