#pragma once

// Private to pbd::planning: the occupied voxels of an OcTree one by one.

#include <octomap/OcTree.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace pbd::planning::detail {

/// Calls f(centre, log_odds) for every occupied voxel of `map` at its
/// resolution: a pruned leaf, larger than one voxel, is each of its voxels.
template <class F>
void for_each_occupied_voxel(const octomap::OcTree& map, F&& f) {
  const double res = map.getResolution();
  for (auto it = map.begin_leafs(); it != map.end_leafs(); ++it) {
    if (!map.isNodeOccupied(*it)) continue;
    const double size = it.getSize();
    const int n = std::max(1, static_cast<int>(std::lround(size / res)));
    const Eigen::Vector3d corner = Eigen::Vector3d(it.getX(), it.getY(), it.getZ()) -
                                   Eigen::Vector3d::Constant(size / 2 - res / 2);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k)
          f(Eigen::Vector3d(corner + res * Eigen::Vector3d(i, j, k)), it->getLogOdds());
  }
}

}  // namespace pbd::planning::detail
