#include "bodies.hpp"

#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>

namespace pbd::planning::collision_detail {
namespace {

std::shared_ptr<fcl::CollisionGeometryd> make_geometry(const Shape& s) {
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

// Half the extent along each root-frame axis of primitive `s` turned by `R`
// (exact: a box's corners, a cylinder's rims), with a nanometre to spare
// for rounding.
Eigen::Vector3d turned_half_extents(const Shape& s, const Eigen::Matrix3d& R) {
  Eigen::Vector3d h = Eigen::Vector3d::Zero();
  switch (s.type) {
    case Shape::Type::kBox:
      h = R.cwiseAbs() * s.half_extents();
      break;
    case Shape::Type::kCylinder:
      for (int i = 0; i < 3; ++i)
        h[i] = std::abs(R(i, 2)) * s.size.y() / 2 +
               s.size.x() * std::sqrt(std::max(0.0, 1 - R(i, 2) * R(i, 2)));
      break;
    case Shape::Type::kSphere:
      h.setConstant(s.size.x());
      break;
  }
  return h.array() + 1e-9;
}

// Half the width of body `m` along unit direction `n` (root frame).
double half_width(const Body& m, const Eigen::Vector3d& n) {
  const Eigen::Matrix3d& R = m.pose.linear();
  switch (m.shape.type) {
    case Shape::Type::kBox:
      return (m.shape.size.x() * std::abs(n.dot(R.col(0))) +
              m.shape.size.y() * std::abs(n.dot(R.col(1))) +
              m.shape.size.z() * std::abs(n.dot(R.col(2)))) /
             2;
    case Shape::Type::kCylinder: {
      const double along = n.dot(R.col(2));
      return m.shape.size.y() / 2 * std::abs(along) +
             m.shape.size.x() * std::sqrt(std::max(0.0, 1 - along * along));
    }
    case Shape::Type::kSphere:
      return m.shape.size.x();
  }
  return 0;
}

}  // namespace

void sync_fcl(Body& b) {
  with_pose(b);
  if (!b.fcl) {
    b.fcl =
        std::make_unique<fcl::CollisionObjectd>(make_geometry(b.shape), fcl::Transform3d(b.pose));
    b.fcl_stale = false;
    return;
  }
  if (!b.fcl_stale) return;
  b.fcl->setTransform(fcl::Transform3d(b.pose));
  b.fcl_stale = false;
}

void set_fixed(Body& b, const Eigen::Isometry3d& pose) {
  b.pose = pose;
  b.pose_stale = false;
  b.fcl_stale = true;
  if (b.primitive) {
    const Eigen::Vector3d h = turned_half_extents(b.shape, pose.linear());
    b.lo = pose.translation() - h;
    b.hi = pose.translation() + h;
  } else {
    sync_fcl(b);
    b.fcl->computeAABB();
    b.lo = b.fcl->getAABB().min_;
    b.hi = b.fcl->getAABB().max_;
  }
  b.centre = pose.translation();
  b.to_shape = pose.inverse();
  b.fixed = true;
}

Body make_body(BodyKind kind, std::string name, int link, const Shape& shape,
               const Eigen::Isometry3d& offset) {
  Body b;
  b.kind = kind;
  b.name = std::move(name);
  b.link = link;
  b.offset = offset;
  b.primitive = true;
  b.shape = shape;
  b.radius = shape.bounding_radius();
  if (b.robot()) b.cover = std::make_shared<const Spheres>(cover(shape));
  b.pose = offset;
  b.fcl_stale = true;
  if (link < 0) set_fixed(b, offset);
  return b;
}

Body copy_body(const Body& b) {
  Body c;
  c.kind = b.kind;
  c.name = b.name;
  c.object = b.object;
  c.link = b.link;
  c.offset = b.offset;
  c.primitive = b.primitive;
  c.shape = b.shape;
  c.radius = b.radius;
  c.centre = b.centre;
  c.lo = b.lo;
  c.hi = b.hi;
  c.touch_links = b.touch_links;
  c.cover = b.cover;
  c.pose = b.pose;
  c.to_shape = b.to_shape;
  c.fixed = b.fixed;
  c.fcl_stale = true;
  return c;
}

std::vector<Body> make_link_bodies(const RobotModel& model) {
  std::vector<Body> bodies;
  for (std::size_t l = 0; l < model.links().size(); ++l)
    for (const auto& g : model.links()[l].collision)
      bodies.push_back(make_body(BodyKind::kLink, "link " + model.links()[l].name,
                                 static_cast<int>(l), g.shape, g.origin));
  return bodies;
}

void add_scene_bodies(const Scene& scene, std::vector<Body>& bodies) {
  for (const auto& a : scene.attached()) {
    Body b = make_body(BodyKind::kAttached, "attached " + a.object.name, a.link, a.object.shape,
                       a.object.pose);
    b.object = a.object.name;
    b.touch_links = a.touch_links;
    bodies.push_back(std::move(b));
  }
  if (scene.table()) {
    const Table& t = *scene.table();
    bodies.push_back(make_body(BodyKind::kTable, "table", -1,
                               Shape::box(t.size.x(), t.size.y(), t.thickness),
                               t.pose * Eigen::Translation3d(0, 0, -t.thickness / 2)));
  }
  for (const auto& o : scene.objects()) {
    Body b = make_body(BodyKind::kObject, "object " + o.name, -1, o.shape, o.pose);
    b.object = o.name;
    bodies.push_back(std::move(b));
  }
  if (scene.octomap()) {
    Body b;
    b.kind = BodyKind::kOctomap;
    b.name = "octomap";
    b.fcl = std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::OcTreed>(scene.octomap()),
                                                    fcl::Transform3d::Identity());
    set_fixed(b, Eigen::Isometry3d::Identity());
    bodies.push_back(std::move(b));
  }
}

bool pair_checked(const RobotModel& model, const Body& a, const Body& b) {
  if (!a.robot() && !b.robot()) return false;  // the world does not collide with itself
  if (a.robot() && b.robot()) {
    if (a.link == b.link) return false;
    if (a.kind == BodyKind::kLink && b.kind == BodyKind::kLink)
      return !model.collision_disabled(a.link, b.link);
    const Body& held = a.kind == BodyKind::kAttached ? a : b;
    const Body& other = a.kind == BodyKind::kAttached ? b : a;
    return other.kind == BodyKind::kAttached ||
           std::find(held.touch_links.begin(), held.touch_links.end(), other.link) ==
               held.touch_links.end();
  }
  return true;
}

double exact_distance(Body& a, Body& b) {
  sync_fcl(a);
  sync_fcl(b);
  fcl::DistanceRequestd request;
  fcl::DistanceResultd result;
  const double d = fcl::distance(a.fcl.get(), b.fcl.get(), request, result);
  return d <= 0 ? -1.0 : d;
}

bool narrow_phase(Body& a, Body& b) {
  sync_fcl(a);
  sync_fcl(b);
  fcl::CollisionRequestd request;  // one contact, no contact details
  fcl::CollisionResultd result;
  fcl::collide(a.fcl.get(), b.fcl.get(), request, result);
  return result.isCollision();
}

Fine spheres_to_shape(const Body& m, const Shape& s, const Eigen::Isometry3d& to_shape) {
  Centres p;
  transform(to_shape * m.pose, m.cover->centres, p);
  Row d;
  switch (s.type) {
    case Shape::Type::kBox: {
      const Row qx = p.row(0).abs() - s.size.x() / 2, qy = p.row(1).abs() - s.size.y() / 2,
                qz = p.row(2).abs() - s.size.z() / 2;
      d = (qx.max(0.0).square() + qy.max(0.0).square() + qz.max(0.0).square()).sqrt() +
          qx.max(qy).max(qz).min(0.0);
      break;
    }
    case Shape::Type::kCylinder: {
      const Row radial = (p.row(0).square() + p.row(1).square()).sqrt() - s.size.x();
      const Row axial = p.row(2).abs() - s.size.y() / 2;
      d = (radial.max(0.0).square() + axial.max(0.0).square()).sqrt() + radial.max(axial).min(0.0);
      break;
    }
    case Shape::Type::kSphere:
      d = (p.row(0).square() + p.row(1).square() + p.row(2).square()).sqrt() - s.size.x();
      break;
  }
  return {(d - m.cover->radii).minCoeff(), (d + m.cover->outside).minCoeff() < -kDeep};
}

double plane_bound(const Body& m, const Body& f) {
  const Eigen::Vector3d d = m.pose.translation() - f.pose.translation();
  const Eigen::Matrix3d& F = f.pose.linear();
  switch (f.shape.type) {
    case Shape::Type::kBox: {
      double best = -std::numeric_limits<double>::infinity();
      for (int i = 0; i < 3; ++i)
        best = std::max(best,
                        std::abs(F.col(i).dot(d)) - f.shape.size[i] / 2 - half_width(m, F.col(i)));
      return best;
    }
    case Shape::Type::kCylinder: {
      const Eigen::Vector3d axis = F.col(2);
      const double along = axis.dot(d);
      double best = std::abs(along) - f.shape.size.y() / 2 - half_width(m, axis);
      const Eigen::Vector3d radial = d - along * axis;
      const double r = radial.norm();
      if (r > 1e-9) best = std::max(best, r - f.shape.size.x() - half_width(m, radial / r));
      return best;
    }
    case Shape::Type::kSphere: {
      const double r = d.norm();
      return r > 1e-9 ? r - f.shape.size.x() - half_width(m, d / r) : -f.shape.size.x();
    }
  }
  return -std::numeric_limits<double>::infinity();
}

}  // namespace pbd::planning::collision_detail
