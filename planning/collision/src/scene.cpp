#include "pbd/planning/collision/scene.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "pbd/planning/collision/octomap_voxels.hpp"
#include "pbd/planning/error/error.hpp"

namespace pbd::planning {
namespace {

void check_pose(const Eigen::Isometry3d& pose, const std::string& field) {
  if (!pose.matrix().allFinite())
    throw PlanningError(ErrorKind::kBadRequest, field, "non-finite", "a pose must be finite");
}

[[noreturn]] void unknown(const std::string& name) {
  throw PlanningError(ErrorKind::kUnknownObject, "object", name,
                      "no object of that name in the scene");
}

// True when world point p lies inside the shape at `pose`, grown by `pad`
// (by its bounding box: conservative for cylinders and spheres).
bool inside(const Shape& s, const Eigen::Isometry3d& pose, const Eigen::Vector3d& p, double pad) {
  const Eigen::Vector3d local = pose.inverse() * p;
  return (local.cwiseAbs().array() <= (s.half_extents().array() + pad)).all();
}

}  // namespace

void Scene::set_table(const Table& t) {
  check_pose(t.pose, "table.pose");
  if (!(t.size.minCoeff() > 0) || !(t.thickness > 0))
    throw PlanningError(ErrorKind::kBadRequest, "table.size", std::to_string(t.size.minCoeff()),
                        "table dimensions must be positive");
  table_ = t;
}

void Scene::add_object(const SceneObject& o) {
  if (o.name.empty())
    throw PlanningError(ErrorKind::kBadRequest, "object.name", "", "an object needs a name");
  if (has_object(o.name))
    throw PlanningError(ErrorKind::kBadRequest, "object.name", o.name,
                        "the scene already has an object of that name");
  check_pose(o.pose, "object[" + o.name + "].pose");
  objects_.push_back(o);
}

void Scene::remove_object(const std::string& name) {
  const auto it = std::find_if(objects_.begin(), objects_.end(),
                               [&](const SceneObject& o) { return o.name == name; });
  if (it != objects_.end()) {
    objects_.erase(it);
    return;
  }
  const auto at = std::find_if(attached_.begin(), attached_.end(),
                               [&](const AttachedObject& a) { return a.object.name == name; });
  if (at == attached_.end()) unknown(name);
  attached_.erase(at);
}

void Scene::move_object(const std::string& name, const Eigen::Isometry3d& pose) {
  check_pose(pose, "object[" + name + "].pose");
  for (auto& o : objects_)
    if (o.name == name) {
      o.pose = pose;
      return;
    }
  unknown(name);
}

const SceneObject& Scene::object(const std::string& name) const {
  for (const auto& o : objects_)
    if (o.name == name) return o;
  unknown(name);
}

bool Scene::has_object(const std::string& name) const noexcept {
  return std::any_of(objects_.begin(), objects_.end(),
                     [&](const SceneObject& o) { return o.name == name; }) ||
         attached_object(name) != nullptr;
}

void Scene::attach(const std::string& name, int link, const Eigen::Isometry3d& link_pose,
                   std::vector<int> touch_links) {
  check_pose(link_pose, "attach.link_pose");
  const auto it = std::find_if(objects_.begin(), objects_.end(),
                               [&](const SceneObject& o) { return o.name == name; });
  if (it == objects_.end()) unknown(name);
  AttachedObject a;
  a.object = *it;
  a.object.pose = link_pose.inverse() * it->pose;
  a.link = link;
  a.touch_links = std::move(touch_links);
  objects_.erase(it);
  attached_.push_back(std::move(a));
}

void Scene::detach(const std::string& name, const Eigen::Isometry3d& link_pose) {
  check_pose(link_pose, "detach.link_pose");
  const auto it = std::find_if(attached_.begin(), attached_.end(),
                               [&](const AttachedObject& a) { return a.object.name == name; });
  if (it == attached_.end()) unknown(name);
  SceneObject o = it->object;
  o.pose = link_pose * it->object.pose;
  attached_.erase(it);
  objects_.push_back(std::move(o));
}

const AttachedObject* Scene::attached_object(const std::string& name) const noexcept {
  for (const auto& a : attached_)
    if (a.object.name == name) return &a;
  return nullptr;
}

void Scene::set_octomap(const std::shared_ptr<const octomap::OcTree>& map,
                        const OctomapOptions& options) {
  if (!map || !options.clear_known_objects) {
    octomap_ = map;
    return;
  }
  // A new map of the kept voxels (deleting nodes in place trips OctoMap's
  // own checks on pruned trees). Pruned leaves are larger than one voxel:
  // each of their voxels is judged on its own.
  auto kept = std::make_shared<octomap::OcTree>(map->getResolution());
  kept->setOccupancyThres(map->getOccupancyThres());
  std::optional<Shape> slab;
  Eigen::Isometry3d slab_pose = Eigen::Isometry3d::Identity();
  if (table_) {
    slab = Shape::box(table_->size.x(), table_->size.y(), table_->thickness);
    slab_pose = table_->pose * Eigen::Translation3d(0, 0, -table_->thickness / 2);
  }
  detail::for_each_occupied_voxel(*map, [&](const Eigen::Vector3d& p, float log_odds) {
    bool known = slab && inside(*slab, slab_pose, p, options.padding);
    for (const auto& o : objects_) known = known || inside(o.shape, o.pose, p, options.padding);
    if (!known)
      kept->setNodeValue(octomap::point3d(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                          static_cast<float>(p.z())),
                         log_odds);
  });
  kept->updateInnerOccupancy();
  octomap_ = std::move(kept);
}

}  // namespace pbd::planning
