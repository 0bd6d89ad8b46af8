#pragma once

// Private, shared by the attention analysis and the scene tracker: one
// frame to its object regions, and the points of a region evenly subsampled
// for 3D template matching.

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "pbd/perception/error/error.hpp"
#include "pbd/perception/scene/cloud.hpp"
#include "pbd/perception/scene/table.hpp"
#include "pbd/perception/stereo/depth.hpp"

namespace pbd::perception::detail {

/// Depth -> cloud (table frame) -> table plane and object regions of an RGB
/// pair, into the caller's `frame` and `cloud`. Throws PerceptionError
/// (kImageType for a pair that is not RGB, and what the stages throw).
inline TableScene segment_frame(StereoDepth& depth, const TableSegmenter& segmenter,
                                const api::StereoRig& rig, double far_range_m,
                                const api::ImageRgb8& left, const api::ImageRgb8& right,
                                DepthFrame& frame, PointCloud& cloud) {
  if (left.channels != 3 || right.channels != 3) {
    throw PerceptionError(
        ErrorCode::kImageType, "left",
        std::to_string(left.channels) + "/" + std::to_string(right.channels) + " channels",
        "need an RGB pair");
  }
  depth.compute(left, right, frame);
  depth_to_cloud(frame.depth, left, rig, cloud, far_range_m);
  return segmenter.segment(cloud);
}

/// `mask` (0/255) eroded by `radius` pixels (a pixel stays when its whole
/// (2 radius + 1)^2 square is in the mask) into `out` (resized once, then
/// reused): stereo matching fattens a region's outline with background
/// pixels, which would colour its histograms. Returns the pixels left.
inline std::size_t erode_mask(const api::ImageGray8& mask, int radius, api::ImageGray8& out) {
  out.width = mask.width, out.height = mask.height, out.channels = 1;
  out.data.assign(mask.data.size(), 0);
  std::size_t n = 0;
  for (int v = radius; v < mask.height - radius; ++v) {
    for (int u = radius; u < mask.width - radius; ++u) {
      bool all = true;
      for (int dv = -radius; dv <= radius && all; ++dv) {
        for (int du = -radius; du <= radius && all; ++du) all = mask.at(u + du, v + dv) != 0;
      }
      if (all) out.at(u, v) = 255, ++n;
    }
  }
  return n;
}

/// True when `r` stands on the table: its lowest point is within 3 cm of
/// the objects' least height, or its foot is out of view (the region
/// reaches the image's bottom edge, where an object near the robot is cut
/// off). A region floating above the table is a hand or an arm.
inline bool standing(const ObjectRegion& r, const TablePlane& table, double min_height_m,
                     int image_height) {
  return table.height(r.extent.min()) <= min_height_m + 0.03 ||
         r.pixels.max().y() >= image_height - 3;
}

/// The point of the table plane below (x, y), table frame, m.
inline Eigen::Vector3d on_plane(const TablePlane& table, const Eigen::Vector2d& xy) {
  return {
      xy.x(), xy.y(),
      -(table.normal.x() * xy.x() + table.normal.y() * xy.y() + table.offset) / table.normal.z()};
}

/// Fills `out` (cleared, capacity kept) with at most `max_points` of the
/// valid cloud points under `region`'s mask (table frame, m), every n-th in
/// row-major order.
inline void region_points(const PointCloud& cloud, const ObjectRegion& region,
                          std::size_t max_points, std::vector<Eigen::Vector3d>& out) {
  out.clear();
  const auto& box = region.pixels;
  if (box.isEmpty() || region.mask.empty()) return;
  auto each = [&](auto&& f) {
    for (int v = box.min().y(); v <= box.max().y(); ++v) {
      for (int u = box.min().x(); u <= box.max().x(); ++u) {
        if (region.mask.at(u, v) != 0 && cloud.valid(u, v)) f(u, v);
      }
    }
  };
  std::size_t n = 0;
  each([&](int, int) { ++n; });
  const std::size_t stride = n > max_points ? (n + max_points - 1) / max_points : 1;
  std::size_t i = 0;
  each([&](int u, int v) {
    if (i++ % stride == 0) out.push_back(cloud.point(u, v).cast<double>());
  });
}

/// Whether the depth image of `cloud` (organised, from `rig`'s left
/// camera) could show a point (table frame, m): it projects inside the
/// image onto a pixel with depth, and that pixel's point is not nearer the
/// camera by more than `margin_m` (then something in front hides it). For
/// TemplateMatcher::match(): template points hidden by a hand or another
/// object, or in the columns the right camera does not see, are not missing.
inline std::function<bool(const Eigen::Vector3d&)> observable(const api::StereoRig& rig,
                                                              const PointCloud& cloud,
                                                              double margin_m) {
  return [left_from_table = rig.table_from_left.inverse(), camera = rig.left, &cloud,
          margin_m](const Eigen::Vector3d& p) {
    const Eigen::Vector3d c = left_from_table * p;
    if (c.z() <= 0) return false;
    const Eigen::Vector2d px = camera.project(c);
    const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
    if (u < 0 || v < 0 || u >= cloud.width() || v >= cloud.height() || !cloud.valid(u, v))
      return false;
    return (left_from_table * cloud.point(u, v).cast<double>()).z() > c.z() - margin_m;
  };
}

}  // namespace pbd::perception::detail
