#include "checker_cache.hpp"

namespace pbd::planning::motion_detail {
namespace {

bool same_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return a.matrix() == b.matrix();
}
bool same_object(const SceneObject& a, const SceneObject& b) {
  return a.name == b.name && a.shape.type == b.shape.type && a.shape.size == b.shape.size &&
         same_pose(a.pose, b.pose);
}

}  // namespace

bool same_scene(const Scene& a, const Scene& b) {
  if (a.table().has_value() != b.table().has_value()) return false;
  if (a.table() &&
      (!same_pose(a.table()->pose, b.table()->pose) || a.table()->size != b.table()->size ||
       a.table()->thickness != b.table()->thickness))
    return false;
  if (a.objects().size() != b.objects().size() || a.attached().size() != b.attached().size() ||
      a.octomap() != b.octomap())
    return false;
  for (std::size_t i = 0; i < a.objects().size(); ++i)
    if (!same_object(a.objects()[i], b.objects()[i])) return false;
  for (std::size_t i = 0; i < a.attached().size(); ++i) {
    const AttachedObject &x = a.attached()[i], &y = b.attached()[i];
    if (!same_object(x.object, y.object) || x.link != y.link || x.touch_links != y.touch_links)
      return false;
  }
  return true;
}

bool CheckerCache::matches(const Scene& s, const std::vector<AllowedContact>& a,
                           const Eigen::VectorXd& q, const std::vector<int>& others) const {
  if (!checker || a.size() != allowed.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].object != allowed[i].object || a[i].links != allowed[i].links) return false;
  for (const int v : others)
    if (q[v] != start[v]) return false;
  return same_scene(s, scene);
}

}  // namespace pbd::planning::motion_detail
