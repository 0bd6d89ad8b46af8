#include "pbd/planning/tasks/task_scene.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <numbers>

#include "pbd/api/error.hpp"
#include "pbd/planning/collision/octomap_voxels.hpp"

namespace pbd::planning {
namespace {

double volume(const api::ObjectPart& p) {
  switch (p.shape) {
    case api::Shape::kBox:
      return p.size.prod();
    case api::Shape::kCylinder:
      return std::numbers::pi * p.radius() * p.radius() * p.size.z();
    case api::Shape::kSphere:
      return 4.0 / 3.0 * std::numbers::pi * std::pow(p.radius(), 3);
  }
  return 0;
}

// Extents of an entry: its own dimensions, else its template's bounds.
Eigen::Vector3d extents(const api::SceneObjectEntry& e, const api::ObjectCatalog& catalog) {
  if ((e.dimensions.array() > 0).all()) return e.dimensions;
  if (const auto* t = catalog.find(e.label)) return t->bounds().sizes();
  return Eigen::Vector3d::Zero();
}

// Sorted horizontal extents, then height: a yawed object's x and y may swap.
Eigen::Vector3d canonical(const Eigen::Vector3d& d) {
  return Eigen::Vector3d(std::min(d.x(), d.y()), std::max(d.x(), d.y()), d.z());
}

double size_difference(const Eigen::Vector3d& model, const Eigen::Vector3d& scene) {
  if (!(model.array() > 0).all() || !(scene.array() > 0).all()) return 0.5;
  const Eigen::Vector3d a = canonical(model), b = canonical(scene);
  return ((a - b).cwiseAbs().array() / a.cwiseMax(b).array()).mean();
}

template <class H>
double hue_distance(const H& a, const H& b) {
  double sa = 0, sb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sa += a[i];
    sb += b[i];
  }
  if (sa <= 0 || sb <= 0) return 0.5;
  double d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d += std::abs(a[i] / sa - b[i] / sb);
  return d / 2;
}

std::string quoted_list(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i)
    s += (i == 0 ? "" : i + 1 == names.size() ? " and " : ", ") + names[i];
  return s;
}

// Least-cost one-to-one assignment of `rows` model objects to `cols` scene
// objects by exhaustive search (a task has a handful of objects of one
// label); `forbid` = (row, col) pair that may not be used, or (-1, -1).
struct Assignment {
  std::vector<int> col;
  double cost = std::numeric_limits<double>::infinity();
};
void search(const std::vector<std::vector<double>>& cost, std::size_t row, std::vector<int>& cur,
            std::vector<bool>& used, double acc, const std::pair<int, int>& forbid,
            Assignment& best) {
  if (acc >= best.cost) return;
  if (row == cost.size()) {
    best.col = cur;
    best.cost = acc;
    return;
  }
  for (std::size_t c = 0; c < used.size(); ++c) {
    if (used[c] || (forbid.first == static_cast<int>(row) && forbid.second == static_cast<int>(c)))
      continue;
    used[c] = true;
    cur[row] = static_cast<int>(c);
    search(cost, row + 1, cur, used, acc + cost[row][c], forbid, best);
    used[c] = false;
  }
}
// Assignments an exhaustive search may visit; past that (a request with
// dozens of same-label objects), each model object in turn takes its
// cheapest free candidate.
constexpr double kMaxSearch = 200000;

Assignment assign(const std::vector<std::vector<double>>& cost, std::size_t cols,
                  std::pair<int, int> forbid = {-1, -1}) {
  Assignment best;
  std::vector<int> cur(cost.size(), -1);
  std::vector<bool> used(cols, false);
  double size = 1;
  for (std::size_t k = 0; k < cost.size(); ++k) size *= static_cast<double>(cols - k);
  if (size <= kMaxSearch) {
    search(cost, 0, cur, used, 0, forbid, best);
    return best;
  }
  best.cost = 0;
  for (std::size_t r = 0; r < cost.size(); ++r) {
    int pick = -1;
    for (std::size_t c = 0; c < cols; ++c) {
      if (used[c] || (forbid.first == static_cast<int>(r) && forbid.second == static_cast<int>(c)))
        continue;
      if (pick < 0 || cost[r][c] < cost[r][static_cast<std::size_t>(pick)])
        pick = static_cast<int>(c);
    }
    if (pick < 0) return Assignment{};  // cannot happen: cols >= rows + 1 when forbidding
    used[static_cast<std::size_t>(pick)] = true;
    best.col.push_back(pick);
    best.cost += cost[r][static_cast<std::size_t>(pick)];
  }
  return best;
}

}  // namespace

Eigen::Isometry3d TableSetup::default_pose() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() =
      Eigen::AngleAxisd(-std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(0.75, 0, 0.75);
  return t;
}

Shape object_shape(const api::SceneObjectEntry& e, const api::ObjectCatalog& catalog,
                   const std::string& field, Eigen::Vector3d& centre) {
  const bool sized = (e.dimensions.array() > 0).all();
  if (e.label == "unknown") {
    if (!sized)
      throw api::InputError(
          field + ".dimensions", "",
          "an 'unknown' object needs its three dimensions (m, > 0) to be planned around");
    centre = Eigen::Vector3d(0, 0, e.dimensions.z() / 2);
    return Shape::box(e.dimensions.x(), e.dimensions.y(), e.dimensions.z());
  }
  const api::ObjectTemplate* t = catalog.find(e.label);
  if (t == nullptr) {
    std::string known;
    for (const auto& o : catalog.objects) known += (known.empty() ? "" : ", ") + o.name;
    throw api::InputError(field + ".label", e.label,
                          "not in the object catalogue (" + known + ") and not 'unknown'");
  }
  const auto main = std::max_element(
      t->parts.begin(), t->parts.end(),
      [](const api::ObjectPart& a, const api::ObjectPart& b) { return volume(a) < volume(b); });
  const Eigen::AlignedBox3d b = t->bounds();
  const double height = b.sizes().z();
  // Scale to the entry's dimensions when given (per axis of the template's bounds).
  const Eigen::Vector3d scale =
      sized ? Eigen::Vector3d(e.dimensions.array() / b.sizes().array()) : Eigen::Vector3d::Ones();
  const Eigen::Vector3d c = main->pose.translation();
  centre = Eigen::Vector3d(c.x() * scale.x(), c.y() * scale.y(), b.center().z() * scale.z());
  switch (main->shape) {
    case api::Shape::kBox:
      return Shape::box(main->size.x() * scale.x(), main->size.y() * scale.y(), height * scale.z());
    case api::Shape::kCylinder:
      return Shape::cylinder(main->radius() * std::min(scale.x(), scale.y()), height * scale.z());
    case api::Shape::kSphere:
      return Shape::sphere(main->radius() * scale.minCoeff());
  }
  return Shape::box(b.sizes().x(), b.sizes().y(), b.sizes().z());
}

Scene build_scene(const api::SceneDescription& d, const api::ObjectCatalog& catalog,
                  const TableSetup& table) {
  Scene s;
  Table t;
  t.pose = table.pose;
  t.size = table.size;
  t.thickness = table.thickness;
  s.set_table(t);
  for (std::size_t i = 0; i < d.objects.size(); ++i) {
    const auto& e = d.objects[i];
    const std::string field = "scene.objects[" + std::to_string(i) + "]";
    Eigen::Vector3d centre;
    const Shape shape = object_shape(e, catalog, field, centre);
    // Object frame: the base centre at `position`, turned by `yaw`.
    const Eigen::Isometry3d base =
        table.pose * Eigen::Translation3d(e.position + Eigen::Vector3d(0, 0, table.clearance)) *
        Eigen::AngleAxisd(e.yaw, Eigen::Vector3d::UnitZ());
    s.add_object({e.id, shape, base * Eigen::Translation3d(centre)});
  }
  if (!d.octomap_path.empty()) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(d.octomap_path, ec))
      throw api::InputError("scene.octomap_path", d.octomap_path, "no such file");
    std::unique_ptr<octomap::OcTree> in;
    if (d.octomap_path.ends_with(".bt")) {
      in = std::make_unique<octomap::OcTree>(0.01);
      if (!in->readBinary(d.octomap_path)) in.reset();
    } else {
      std::unique_ptr<octomap::AbstractOcTree> any(octomap::AbstractOcTree::read(d.octomap_path));
      if (auto* tree = dynamic_cast<octomap::OcTree*>(any.get())) {
        in.reset(tree);
        (void)any.release();
      }
    }
    if (!in)
      throw api::InputError("scene.octomap_path", d.octomap_path,
                            "not an OctoMap OcTree file (.bt binary or .ot)");
    // Into the root frame, voxel by voxel.
    auto out = std::make_shared<octomap::OcTree>(in->getResolution());
    out->setOccupancyThres(in->getOccupancyThres());
    detail::for_each_occupied_voxel(*in, [&](const Eigen::Vector3d& v, float) {
      const Eigen::Vector3d p = table.pose * v;
      out->updateNode(octomap::point3d(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                       static_cast<float>(p.z())),
                      true);
    });
    out->updateInnerOccupancy();
    s.set_octomap(out);
  }
  return s;
}

api::Result<MatchResult, MatchFailure> match_objects(const api::TaskModel& task,
                                                     const api::SceneDescription& scene,
                                                     const api::ObjectCatalog& catalog,
                                                     const MatchOptions& o) {
  using R = api::Result<MatchResult, MatchFailure>;
  // Only the objects the task acts on or relates to need a counterpart.
  std::map<std::string, std::vector<std::size_t>>
      models_by_label;  // label -> indices into task.objects
  for (std::size_t i = 0; i < task.objects.size(); ++i)
    models_by_label[task.objects[i].label].push_back(i);
  MatchResult out;
  std::vector<BoundObject> bound(task.objects.size());
  for (const auto& [label, models] : models_by_label) {
    std::vector<std::size_t> cands;
    for (std::size_t j = 0; j < scene.objects.size(); ++j)
      if (scene.objects[j].label == label) cands.push_back(j);
    if (cands.size() < models.size()) {
      const auto& first = task.objects[models[cands.size()]];
      MatchFailure f;
      f.model_object = first.id;
      f.label = label;
      if (models.size() == 1) {
        f.message = "the task needs a '" + label + "' (" + first.id + ") and the scene has none";
      } else {
        std::vector<std::string> ids;
        for (const auto m : models) ids.push_back(task.objects[m].id);
        f.message = "the task needs " + std::to_string(models.size()) + " '" + label +
                    "' objects (" + quoted_list(ids) + ") and the scene has " +
                    (cands.empty() ? std::string("none") : std::to_string(cands.size()));
      }
      return R::fail(std::move(f));
    }
    std::vector<std::vector<double>> cost(models.size(), std::vector<double>(cands.size()));
    std::vector<std::vector<std::pair<double, double>>> parts(
        models.size(), std::vector<std::pair<double, double>>(cands.size()));
    for (std::size_t r = 0; r < models.size(); ++r)
      for (std::size_t c = 0; c < cands.size(); ++c) {
        const auto& m = task.objects[models[r]];
        const auto& e = scene.objects[cands[c]];
        const double h = hue_distance(m.hue_histogram, e.hue_histogram);
        const double s = size_difference(m.dimensions, extents(e, catalog));
        parts[r][c] = {h, s};
        cost[r][c] = h + o.size_weight * s;
      }
    const Assignment best = assign(cost, cands.size());
    for (std::size_t r = 0; r < models.size(); ++r) {
      // Is there an almost as good assignment that binds this model elsewhere?
      if (cands.size() > 1) {
        const Assignment alt = assign(cost, cands.size(), {static_cast<int>(r), best.col[r]});
        if (alt.cost - best.cost < o.ambiguity_margin) {
          const auto& m = task.objects[models[r]];
          MatchFailure f;
          f.model_object = m.id;
          f.label = label;
          f.message = "the task needs a '" + label + "' (" + m.id +
                      ") and the scene has several that look alike (" +
                      quoted_list({scene.objects[cands[static_cast<std::size_t>(best.col[r])]].id,
                                   scene.objects[cands[static_cast<std::size_t>(alt.col[r])]].id}) +
                      "): give their hue histograms or dimensions, or remove one";
          return R::fail(std::move(f));
        }
      }
      const std::size_t c = static_cast<std::size_t>(best.col[r]);
      bound[models[r]] = {task.objects[models[r]].id, label, scene.objects[cands[c]].id,
                          parts[r][c].first, parts[r][c].second};
    }
  }
  for (auto& b : bound) out.binding[b.model_object] = b.scene_object;
  out.objects = std::move(bound);
  return R::ok(std::move(out));
}

}  // namespace pbd::planning
