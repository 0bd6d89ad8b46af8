#pragma once

// Camera models shared by the stereo renderer (sim), calibration and depth
// (perception). Camera frames follow OpenCV: x right, y down, z forward
// along the optical axis; pixel (u, v) = (fx x / z + cx, fy y / z + cy) with
// pixel centres at integer coordinates.

#include <Eigen/Geometry>

namespace pbd::api {

/// A pinhole camera without distortion (a rectified camera), pixels.
struct PinholeCamera {
  int width = 0;   ///< image columns, pixels
  int height = 0;  ///< image rows, pixels
  double fx = 0;   ///< focal length along u, pixels
  double fy = 0;   ///< focal length along v, pixels
  double cx = 0;   ///< principal point u, pixels
  double cy = 0;   ///< principal point v, pixels

  /// Pixel of a point `p` in this camera's frame (p.z() > 0), pixels.
  [[nodiscard]] Eigen::Vector2d project(const Eigen::Vector3d& p) const {
    return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
  }
  /// Point at depth z (m, along the optical axis) seen at pixel (u, v).
  [[nodiscard]] Eigen::Vector3d unproject(double u, double v, double z) const {
    return {(u - cx) / fx * z, (v - cy) / fy * z, z};
  }
};

/// A stereo pair on the robot's head. The left camera is the reference: depth
/// and disparity images are in its frame. A rectified pair (what the
/// renderer produces and what depth expects) has `right == left` and
/// `left_from_right` a pure translation of `baseline_m` along the left x axis.
struct StereoRig {
  PinholeCamera left;   ///< left camera intrinsics
  PinholeCamera right;  ///< right camera intrinsics
  /// Pose of the right camera in the left camera frame (a point p_r in the
  /// right frame is at left_from_right * p_r in the left frame); metres.
  Eigen::Isometry3d left_from_right = Eigen::Isometry3d::Identity();
  /// Pose of the left camera in the table frame (origin at the centre of
  /// the table top, z up, x to the robot's right, y away from the robot): the
  /// head pose; metres.
  Eigen::Isometry3d table_from_left = Eigen::Isometry3d::Identity();

  /// Distance between the two optical centres, m.
  [[nodiscard]] double baseline_m() const { return left_from_right.translation().norm(); }
  /// Disparity (pixels) of a point at depth z (m) in a rectified pair.
  [[nodiscard]] double disparity_at(double z_m) const { return left.fx * baseline_m() / z_m; }
  /// Depth (m) of a disparity d (pixels) in a rectified pair.
  [[nodiscard]] double depth_at(double disparity_px) const {
    return left.fx * baseline_m() / disparity_px;
  }

  /// A rectified pair: both cameras `camera`, the right one `baseline_m` to
  /// the right of the left one, the left one at `table_from_left`.
  [[nodiscard]] static StereoRig rectified(const PinholeCamera& camera, double baseline_m,
                                           const Eigen::Isometry3d& table_from_left) {
    StereoRig r;
    r.left = camera;
    r.right = camera;
    r.left_from_right = Eigen::Isometry3d::Identity();
    r.left_from_right.translation() = Eigen::Vector3d(baseline_m, 0, 0);
    r.table_from_left = table_from_left;
    return r;
  }
};

}  // namespace pbd::api
