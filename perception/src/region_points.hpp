#pragma once

// Private, shared by the attention analysis and the scene tracker: one
// frame to its object regions, and the points of a region evenly subsampled
// for 3D template matching.

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "pbd/perception/cloud.hpp"
#include "pbd/perception/depth.hpp"
#include "pbd/perception/error.hpp"
#include "pbd/perception/table.hpp"

namespace pbd::perception::detail {

/// Depth -> cloud (table frame) -> table plane and object regions of an RGB
/// pair, into the caller's `frame` and `cloud`. Throws PerceptionError
/// (kImageType for a pair that is not RGB, and what the stages throw).
inline TableScene segment_frame(StereoDepth& depth, const TableSegmenter& segmenter, const api::StereoRig& rig, double far_range_m,
                                const api::ImageRgb8& left, const api::ImageRgb8& right, DepthFrame& frame, PointCloud& cloud) {
  if (left.channels != 3 || right.channels != 3) {
    throw PerceptionError(ErrorCode::kImageType, "left", std::to_string(left.channels) + "/" + std::to_string(right.channels) + " channels",
                          "need an RGB pair");
  }
  depth.compute(left, right, frame);
  depth_to_cloud(frame.depth, left, rig, cloud, far_range_m);
  return segmenter.segment(cloud);
}

/// The point of the table plane below (x, y), table frame, m.
inline Eigen::Vector3d on_plane(const TablePlane& table, const Eigen::Vector2d& xy) {
  return {xy.x(), xy.y(), -(table.normal.x() * xy.x() + table.normal.y() * xy.y() + table.offset) / table.normal.z()};
}

/// Fills `out` (cleared, capacity kept) with at most `max_points` of the
/// valid cloud points under `region`'s mask (table frame, m), every n-th in
/// row-major order.
inline void region_points(const PointCloud& cloud, const ObjectRegion& region, std::size_t max_points, std::vector<Eigen::Vector3d>& out) {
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

}  // namespace pbd::perception::detail
