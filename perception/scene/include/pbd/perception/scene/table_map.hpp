#pragma once

// The octomap of the table: an OctoMap occupancy tree updated from each
// depth frame with its sensor origin (rays clear free space, endpoints are
// occupied), at a configurable resolution. An object that moves is cleared
// from where it was by the rays that now pass through its old place (or at
// once with clear_box()). Saved and loaded as .bt/.ot. The queries here are
// the ones planning needs for collision checking; planning that wants the
// octomap::OcTree itself includes octree_access.hpp, or reads the stream of
// write_binary() with octomap::OcTree::readBinary. No OctoMap types in this
// header.
//
// insert() computes the same free and occupied voxel sets as OctoMap's
// insertPointCloud (discretize = false) or its discretised variant (one ray
// per endpoint voxel, the default), marking them in a dense grid over the
// frame's bounding box instead of hash sets, and merges them into the tree
// block by block: whole free or occupied cubes update one (pruned) node, as
// OctoMap's per-voxel updates followed by pruning would leave them.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "pbd/perception/scene/cloud.hpp"

namespace pbd::perception {

/// Octomap settings (OctoMap's defaults for the sensor model).
struct TableMapOptions {
  double resolution_m = 0.01;  ///< leaf voxel edge, m
  double max_range_m = -1;    ///< longer rays clear free space up to this range only; < 0: no limit
  double prob_hit = 0.7;      ///< occupancy probability of an endpoint update
  double prob_miss = 0.4;     ///< occupancy probability of a free-space update
  double clamp_min = 0.1192;  ///< lower clamping probability
  double clamp_max = 0.971;   ///< upper clamping probability
  /// One ray per endpoint voxel (as OctoMap's discretize, which aims at the
  /// voxel centre; here at the first point in the voxel): several times fewer rays. false: one ray
  /// per point, exactly the voxel sets of OcTree::insertPointCloud.
  bool discretize = true;
};

/// What the map knows about a point.
enum class Occupancy { kUnknown = 0, kFree = 1, kOccupied = 2 };

/// The table's occupancy tree. Not thread-safe.
class TableMap {
 public:
  /// Throws PerceptionError(kBadOption) for a non-positive resolution or
  /// probabilities outside (0, 1) in the wrong order.
  explicit TableMap(TableMapOptions options = {});
  ~TableMap();
  TableMap(TableMap&&) noexcept;
  TableMap& operator=(TableMap&&) noexcept;
  TableMap(const TableMap&) = delete;
  TableMap& operator=(const TableMap&) = delete;

  /// Integrates the valid points of `cloud` seen from its sensor_origin(),
  /// and clears free space along its far_points() rays (no endpoint).
  /// Throws PerceptionError(kEmptyCloud) if it has no valid point.
  void insert(const PointCloud& cloud);
  /// Integrates points (table frame, m) seen from `origin`, and clears free
  /// space (only) along the rays to `free_ends`. Throws
  /// PerceptionError(kEmptyCloud) for no points.
  void insert(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& origin,
              const std::vector<Eigen::Vector3f>& free_ends = {});
  /// The same through OctoMap's own OcTree::insertPointCloud (no
  /// discretisation): the reference the tests and benchmarks compare with.
  void insert_reference(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& origin);

  /// Occupancy of the voxel holding `p` (table frame, m).
  [[nodiscard]] Occupancy occupancy(const Eigen::Vector3d& p) const;
  /// Occupancy probability of the voxel holding `p`; 0.5 where unknown.
  [[nodiscard]] double probability(const Eigen::Vector3d& p) const;
  /// True when some occupied voxel overlaps `box` (table frame, m); with
  /// `unknown_is_occupied` unknown voxels inside the map's known bounds count too.
  [[nodiscard]] bool any_occupied(const Eigen::AlignedBox3d& box,
                                  bool unknown_is_occupied = false) const;
  /// Centres of the occupied leaf voxels (pruned nodes expanded), table frame, m;
  /// within `box` if it is not empty.
  [[nodiscard]] std::vector<Eigen::Vector3d> occupied_centres(
      const Eigen::AlignedBox3d& box = Eigen::AlignedBox3d()) const;
  /// Integer grid coordinates of the occupied leaf voxels: voxel (i, j, k)
  /// spans [i, i + 1) * resolution along x, and so on.
  [[nodiscard]] std::vector<Eigen::Vector3i> occupied_voxels() const;
  /// Number of occupied leaf voxels.
  [[nodiscard]] std::size_t occupied_count() const;
  /// Grid coordinates of the voxel holding `p`.
  [[nodiscard]] Eigen::Vector3i voxel_of(const Eigen::Vector3d& p) const;

  /// Marks every voxel overlapping `box` free (an object known to have left it).
  void clear_box(const Eigen::AlignedBox3d& box);
  /// Forgets everything.
  void reset();

  /// Writes the map: ".bt" OctoMap binary (maximum-likelihood free/occupied),
  /// ".ot" OctoMap full (with probabilities). Throws PerceptionError: kBadOption
  /// for another extension, kIo if it cannot be written.
  void save(const std::string& path) const;
  /// Reads a .bt or .ot file (its resolution replaces options().resolution_m).
  /// Throws PerceptionError: kIo if it cannot be read or is not an OcTree,
  /// kBadOption for another extension.
  [[nodiscard]] static TableMap load(const std::string& path, TableMapOptions options = {});
  /// The tree in OctoMap's binary format (what octomap::OcTree::readBinary reads).
  void write_binary(std::ostream& out) const;

  [[nodiscard]] double resolution() const noexcept;
  /// Nodes in the tree.
  [[nodiscard]] std::size_t node_count() const noexcept;
  [[nodiscard]] const TableMapOptions& options() const noexcept;

 private:
  friend struct OctreeAccess;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::perception
