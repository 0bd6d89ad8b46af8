#pragma once

// Private: the points of an object region, evenly subsampled, for 3D
// template matching (shared by the attention analysis and the scene tracker).

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "pbd/perception/cloud.hpp"
#include "pbd/perception/table.hpp"

namespace pbd::perception::detail {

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
