#pragma once

// The organised colour point cloud of one depth frame in the table frame: a
// pcl::PointCloud<pcl::PointXYZRGB> of the image's width x height, NaN where
// there is no depth, behind a pimpl so that this header needs no PCL (code
// that wants the PCL cloud includes pcl_access.hpp).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "pbd/api/camera.hpp"
#include "pbd/api/image.hpp"

namespace pbd::perception {

/// An organised cloud: point (u, v) is what left-image pixel (u, v) sees.
class PointCloud {
 public:
  PointCloud();
  ~PointCloud();
  PointCloud(PointCloud&&) noexcept;
  PointCloud& operator=(PointCloud&&) noexcept;
  PointCloud(const PointCloud&);             ///< deep copy
  PointCloud& operator=(const PointCloud&);  ///< deep copy

  [[nodiscard]] int width() const noexcept;
  [[nodiscard]] int height() const noexcept;
  /// Points with a finite position.
  [[nodiscard]] std::size_t valid_count() const noexcept;
  /// True when pixel (u, v) has a point.
  [[nodiscard]] bool valid(int u, int v) const noexcept;
  /// Position of pixel (u, v)'s point in the table frame, m (NaN if invalid).
  [[nodiscard]] Eigen::Vector3f point(int u, int v) const noexcept;
  /// Colour of pixel (u, v), RGB.
  [[nodiscard]] std::array<std::uint8_t, 3> colour(int u, int v) const noexcept;
  /// The finite points, table frame, m, in row-major pixel order.
  [[nodiscard]] std::vector<Eigen::Vector3f> valid_points() const;
  /// For each pixel whose depth was +infinity (seen beyond the range): the
  /// point of its ray at the far range, table frame, m. The octomap clears
  /// free space along these rays without marking an endpoint.
  [[nodiscard]] const std::vector<Eigen::Vector3f>& far_points() const noexcept;
  /// Where the left camera's optical centre was, table frame, m (the origin
  /// of every ray, for the octomap).
  [[nodiscard]] const Eigen::Vector3d& sensor_origin() const noexcept;

 private:
  friend struct CloudAccess;
  friend void depth_to_cloud(const api::DepthImage& depth, const api::ImageRgb8& colour,
                             const api::StereoRig& rig, PointCloud& out, double far_range_m);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Fills `out` from a depth image (m; NaN invalid; +infinity beyond the
/// range, which become far_points() at depth `far_range_m`) and the matching
/// left colour image of `rig` (rectified; its table_from_left places the
/// cloud in the table frame). Reuses `out`'s storage. Throws PerceptionError:
/// kImageSize if depth, colour and rig differ in size, kImageType if the
/// colour image is not RGB, kEmptyCloud if no pixel has a depth.
void depth_to_cloud(const api::DepthImage& depth, const api::ImageRgb8& colour,
                    const api::StereoRig& rig, PointCloud& out, double far_range_m = 1.01);

}  // namespace pbd::perception
