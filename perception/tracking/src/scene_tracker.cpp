#include "pbd/perception/tracking/scene_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>

#include "pbd/perception/objects/object_localisation.hpp"
#include "pbd/perception/scene/cloud.hpp"
#include "pbd/perception/scene/region_points.hpp"

namespace pbd::perception {

struct SceneTracker::Impl {
  Impl(const api::StereoRig& r, const api::ObjectCatalog& catalog, ObjectLibrary lib,
       const SceneTrackerOptions& o)
      : rig(r),
        library(std::move(lib)),
        options(o),
        depth(r, o.depth),
        segmenter(o.table),
        map(o.map),
        matcher(catalog.objects, o.templates) {
    for (const auto& t : catalog.objects) names.push_back(t.name);
    if (o.max_template_points < 10) {
      throw PerceptionError(ErrorCode::kBadOption, "max_template_points",
                            std::to_string(o.max_template_points), "must be >= 10");
    }
    if (library.recogniser.models().empty())
      throw PerceptionError(ErrorCode::kBadOption, "library", "empty", "no stored object model");
  }

  // True when the frame sees the table (not an object, not nothing) where
  // `p` (table frame) stands: the object that was there has left.
  [[nodiscard]] bool sees_table_at(const Eigen::Vector3d& p, const TableScene& scene) const {
    const Eigen::Vector3d c = rig.table_from_left.inverse() * p;
    if (c.z() <= 0) return false;
    const Eigen::Vector2d px = rig.left.project(c);
    const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
    if (u < 0 || v < 0 || u >= cloud.width() || v >= cloud.height()) return false;
    return scene.table_mask.at(u, v) != 0;
  }

  api::StereoRig rig;
  ObjectLibrary library;
  SceneTrackerOptions options;
  std::vector<std::string> names;
  StereoDepth depth;
  TableSegmenter segmenter;
  TableMap map;
  TemplateMatcher matcher;
  DepthFrame frame;
  PointCloud cloud;
  api::SceneDescription scene;
  std::vector<Eigen::AlignedBox3d> boxes;  // per scene object: its region's extent
  std::uint64_t ok = 0, failed = 0;
};

SceneTracker::SceneTracker(const api::StereoRig& rig, const api::ObjectCatalog& catalog,
                           ObjectLibrary library, const SceneTrackerOptions& options) {
  if (catalog.objects.empty())
    throw PerceptionError(ErrorCode::kBadOption, "catalog", "empty", "no object template");
  impl_ = std::make_unique<Impl>(rig, catalog, std::move(library), options);
}
SceneTracker::~SceneTracker() = default;
SceneTracker::SceneTracker(SceneTracker&&) noexcept = default;
SceneTracker& SceneTracker::operator=(SceneTracker&&) noexcept = default;

const api::SceneDescription& SceneTracker::scene() const noexcept { return impl_->scene; }
const TableMap& SceneTracker::map() const noexcept { return impl_->map; }
std::uint64_t SceneTracker::frames_ok() const noexcept { return impl_->ok; }
std::uint64_t SceneTracker::frames_failed() const noexcept { return impl_->failed; }

api::Result<api::SceneDescription, FrameError> SceneTracker::update(const api::ImageRgb8& left,
                                                                    const api::ImageRgb8& right,
                                                                    double stamp_s) {
  using R = api::Result<api::SceneDescription, FrameError>;
  auto& s = *impl_;
  TableScene seg;
  try {
    seg = detail::segment_frame(s.depth, s.segmenter, s.rig, s.options.depth.max_range_m, left,
                                right, s.frame, s.cloud);
  } catch (const PerceptionError& e) {
    ++s.failed;
    return R::fail(FrameError{e.code(), e.field(), e.what()});
  }

  // This frame's objects: regions standing on the table, recognised.
  std::vector<api::SceneObjectEntry> found;
  std::vector<Eigen::AlignedBox3d> found_boxes;
  std::map<std::string, int> used;
  for (const auto& r : seg.objects) {
    if (static_cast<int>(r.points) < s.options.min_object_points ||
        !detail::standing(r, seg.table, s.options.table.min_height_m, left.height)) {
      continue;
    }
    api::SceneObjectEntry e;
    const Eigen::Vector3d lo = r.extent.min(), hi = r.extent.max();
    const Eigen::Vector2d centre = (lo.head<2>() + hi.head<2>()) / 2;
    const double plane_z = detail::on_plane(seg.table, centre).z();
    e.position = Eigen::Vector3d(centre.x(), centre.y(), plane_z);
    e.dimensions = Eigen::Vector3d(std::max(1e-3, hi.x() - lo.x()), std::max(1e-3, hi.y() - lo.y()),
                                   std::max(1e-3, hi.z() - plane_z));
    e.label = kUnknownLabel;
    try {
      const auto model = describe_region(left, r.mask, s.library.palette, s.library.describe);
      e.hue_histogram = model.hue_histogram;
      e.label = s.library.recogniser.recognise(model).label;
    } catch (const PerceptionError&) {
      // (a region with no pixel pair: unknown)
    }
    const auto it = std::find(s.names.begin(), s.names.end(), e.label);
    if (it != s.names.end()) {
      ObjectLocalisationOptions fit;
      fit.max_template_points = s.options.max_template_points;
      const auto index = static_cast<std::size_t>(it - s.names.begin());
      const auto first = fit_template(s.matcher, index, r, seg, s.cloud, s.rig, {}, fit);
      // A fit the depth image does not bear out (the object mostly hidden,
      // the template where the image sees through it, a loose fit, another
      // fit as good away from it) would put the catalogue's geometry where
      // the object may not be: keep the region's box, which is what was
      // seen (as when too few points match). A fit slid along a merged
      // region is found again (settle_fit()).
      const auto m = first ? std::optional<SettledFit>(
                                 settle_fit(s.matcher, index, r, seg, s.cloud, s.rig, *first, fit))
                           : std::nullopt;
      if (m && m->doubt == LocationDoubt::kNone) {
        e.position = m->match.table_from_object.translation();
        const Eigen::Matrix3d rot = m->match.table_from_object.linear();
        e.yaw = std::atan2(rot(1, 0), rot(0, 0));
        e.dimensions = Eigen::Vector3d::Zero();  // the catalogue's geometry
      }
    }
    const int n = used[e.label]++;
    e.id = (e.label == kUnknownLabel ? std::string("unknown-") + std::to_string(n)
            : n == 0                 ? e.label
                                     : e.label + "-" + std::to_string(n));
    found.push_back(std::move(e));
    found_boxes.push_back(r.extent);
  }

  // Objects of the last scene: where the table is seen now at their place
  // they have moved (clear their box); where they are hidden (by the hand)
  // and no new region is near, they are kept.
  for (std::size_t i = 0; i < s.scene.objects.size(); ++i) {
    const auto& old = s.scene.objects[i];
    const bool near = std::any_of(found.begin(), found.end(), [&](const api::SceneObjectEntry& f) {
      return (f.position.head<2>() - old.position.head<2>()).norm() < s.options.moved_m;
    });
    if (near) continue;
    const Eigen::Vector3d mid =
        old.position + Eigen::Vector3d(0, 0, 0.5 * (s.boxes[i].max().z() - s.boxes[i].min().z()));
    if (s.sees_table_at(old.position + Eigen::Vector3d(0, 0, 0.005), seg) ||
        s.sees_table_at(mid, seg)) {
      Eigen::AlignedBox3d b = s.boxes[i];
      b.min() -= Eigen::Vector3d::Constant(0.01);
      b.max() += Eigen::Vector3d::Constant(0.01);
      b.min().z() = std::max(b.min().z(), 0.005);
      s.map.clear_box(b);
    } else {
      api::SceneObjectEntry kept = old;
      const int n = used[kept.label]++;
      kept.id = (kept.label == kUnknownLabel ? std::string("unknown-") + std::to_string(n)
                 : n == 0                    ? kept.label
                                             : kept.label + "-" + std::to_string(n));
      found.push_back(std::move(kept));
      found_boxes.push_back(s.boxes[i]);
    }
  }
  try {
    s.map.insert(s.cloud);
  } catch (const PerceptionError& e) {
    ++s.failed;
    return R::fail(FrameError{e.code(), e.field(), e.what()});
  }
  s.scene.objects = std::move(found);
  s.boxes = std::move(found_boxes);
  ++s.scene.revision;
  s.scene.stamp_s = stamp_s;
  ++s.ok;
  return R::ok(s.scene);
}

void SceneTracker::save_map(const std::string& path) {
  const std::filesystem::path p(path);
  const std::string tmp =
      (p.parent_path() / (p.stem().string() + ".tmp" + p.extension().string())).string();
  impl_->map.save(tmp);
  std::error_code ec;
  std::filesystem::rename(tmp, p, ec);
  if (ec)
    throw PerceptionError(ErrorCode::kIo, "octomap_path", path,
                          "cannot rename " + tmp + ": " + ec.message());
  impl_->scene.octomap_path = path;
}

}  // namespace pbd::perception
