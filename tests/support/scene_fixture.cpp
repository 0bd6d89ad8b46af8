#include "scene_fixture.hpp"

namespace pbd::planning::test {

Table table() {
  Table t;
  t.pose.translation() = Eigen::Vector3d(0.75, 0, 0.75);
  t.size = Eigen::Vector2d(0.8, 1.2);
  return t;
}

Scene table_scene() {
  Scene s;
  s.set_table(table());
  Eigen::Isometry3d cup = Eigen::Isometry3d::Identity();
  cup.translation() = Eigen::Vector3d(0.65, -0.15, 0.75 + 0.002 + 0.06);
  s.add_object({"cup", Shape::cylinder(0.04, 0.12), cup});
  Eigen::Isometry3d box = Eigen::Isometry3d::Identity();
  box.translation() = Eigen::Vector3d(0.70, 0.15, 0.75 + 0.002 + 0.075);
  s.add_object({"box", Shape::box(0.08, 0.08, 0.15), box});
  return s;
}

std::shared_ptr<octomap::OcTree> table_octomap(const Scene& scene, const Eigen::Vector3d& block) {
  auto map = std::make_shared<octomap::OcTree>(0.02);
  auto mark = [&](const Eigen::Vector3d& p) {
    map->updateNode(octomap::point3d(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                     static_cast<float>(p.z())),
                    true);
  };
  for (const auto& o : scene.objects()) {
    const Eigen::Vector3d h = o.shape.half_extents();
    for (double x = -h.x(); x <= h.x() + 1e-9; x += 0.01)
      for (double y = -h.y(); y <= h.y() + 1e-9; y += 0.01)
        for (double z = -h.z(); z <= h.z() + 1e-9; z += 0.01)
          mark(o.pose * Eigen::Vector3d(x, y, z));
  }
  for (double x = -0.03; x <= 0.03 + 1e-9; x += 0.01)
    for (double y = -0.03; y <= 0.03 + 1e-9; y += 0.01)
      for (double z = -0.03; z <= 0.03 + 1e-9; z += 0.01) mark(block + Eigen::Vector3d(x, y, z));
  map->updateInnerOccupancy();
  return map;
}

}  // namespace pbd::planning::test
