#pragma once

// The table and the objects on it (Ogawara et al. §3.4: subtracting the
// table surface from the depth image gives the object regions): the table
// plane by RANSAC (PCL) or from the known table geometry, its removal, and
// Euclidean clustering (PCL) of what stands on it into object regions, each
// with its 3D centroid, extent and image mask. No PCL types in this header.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <vector>

#include "pbd/api/image.hpp"
#include "pbd/perception/scene/cloud.hpp"

namespace pbd::perception {

/// How the table plane is found.
enum class TableMethod {
  kRansac = 0,  ///< RANSAC plane fit (PCL) near the table frame's z axis
  kKnownGeometry =
      1,  ///< the plane TableOptions::known_plane (z = 0 of the table frame by default)
};

/// How the points above the table are clustered.
enum class Clustering {
  /// Euclidean clustering on the organised cloud: two points are linked when
  /// they are within cluster_tolerance_m and at most image_window_px apart in
  /// the image (union-find, linear time); the default.
  kOrganised = 0,
  /// PCL's EuclideanClusterExtraction over a k-d tree of the points: every
  /// pair within cluster_tolerance_m is linked. The reference, several times slower.
  kKdTree = 1,
};

/// Table and object settings; lengths in m, in the table frame.
struct TableOptions {
  TableMethod method = TableMethod::kRansac;
  /// Known plane (a, b, c, d): a x + b y + c z + d = 0 with (a, b, c) the unit
  /// upward normal; the table top of the table frame by default.
  Eigen::Vector4d known_plane = Eigen::Vector4d(0, 0, 1, 0);
  double plane_tolerance_m =
      0.006;  ///< RANSAC inlier distance, and the table's thickness in its mask
  int ransac_iterations = 200;
  int ransac_stride = 4;       ///< RANSAC fits every n-th valid point (all are scored after)
  double max_tilt_rad = 0.26;  ///< the plane's normal is within this of the table frame's z
  /// Where the table top is (x, y in the table frame); points over it are candidates.
  Eigen::AlignedBox2d table_extent =
      Eigen::AlignedBox2d(Eigen::Vector2d(-0.6, -0.4), Eigen::Vector2d(0.6, 0.4));
  double min_height_m = 0.012;  ///< points at least this far above the plane belong to objects
  double max_height_m = 0.45;   ///< and at most this far
  Clustering clustering = Clustering::kOrganised;
  double cluster_tolerance_m = 0.012;  ///< Euclidean clustering distance
  int image_window_px = 2;             ///< kOrganised: neighbours up to this many pixels away
  int min_cluster_points = 30;         ///< smaller clusters are noise
  int max_cluster_points = 500000;
};

/// The table plane in the table frame.
struct TablePlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit, upward
  double offset = 0;                                  ///< normal . p + offset = 0 on the plane, m
  std::size_t inliers = 0;                            ///< points within plane_tolerance_m

  /// Signed height of `p` above the plane, m.
  [[nodiscard]] double height(const Eigen::Vector3d& p) const noexcept {
    return normal.dot(p) + offset;
  }
};

/// One object region: a cluster of points above the table.
struct ObjectRegion {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< mean of its points, table frame, m
  Eigen::AlignedBox3d extent;  ///< axis-aligned bounds of its points, table frame, m
  api::ImageGray8 mask;        ///< left-image mask, 255 on its pixels
  Eigen::AlignedBox2i pixels;  ///< bounding box of its pixels (u, v), inclusive
  std::size_t points = 0;      ///< points in the cluster
};

/// The segmentation of one cloud.
struct TableScene {
  TablePlane table;
  std::vector<ObjectRegion> objects;  ///< largest first
  api::ImageGray8 table_mask;         ///< 255 on pixels of the table plane
  std::size_t object_points = 0;      ///< points above the table before clustering
};

/// Removes the table and clusters the rest. Stateless and thread-safe.
class TableSegmenter {
 public:
  /// Throws PerceptionError(kBadOption) for non-positive tolerances or a
  /// max height not above the min height.
  explicit TableSegmenter(TableOptions options = {});
  /// Segments `cloud`. Throws PerceptionError: kEmptyCloud if it has no valid
  /// point, kNoTable if RANSAC finds no plane near the table's orientation.
  [[nodiscard]] TableScene segment(const PointCloud& cloud) const;
  [[nodiscard]] const TableOptions& options() const noexcept { return options_; }

 private:
  TableOptions options_;
};

}  // namespace pbd::perception
