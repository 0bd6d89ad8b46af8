#pragma once

// Stereo calibration from chessboard image pairs (OpenCV's calibrateCamera
// and stereoCalibrate), written to and read from an OpenCV FileStorage file,
// and rectification maps (stereoRectify, initUndistortRectifyMap) that turn
// raw pairs into the rectified pairs depth.hpp expects. Works on renders of
// sim's chessboard and on real photographs (Debian's opencv-doc stereo set).
// No OpenCV types in this header.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pbd/api/camera.hpp"
#include "pbd/api/image.hpp"

namespace pbd::perception {

/// A chessboard: `cols` x `rows` inner corners, `square_m` apart.
struct ChessboardSpec {
  int cols = 9;             ///< inner corners per row
  int rows = 6;             ///< inner corners per column
  double square_m = 0.025;  ///< square edge, m (sets the unit of the baseline)
};

/// Result of stereo calibration plus its rectification. Pixel units for
/// intrinsics; the unit of T (and baseline) is that of ChessboardSpec::square_m.
struct StereoCalibration {
  int width = 0;   ///< image columns the calibration is for, pixels
  int height = 0;  ///< image rows, pixels
  Eigen::Matrix3d K1 = Eigen::Matrix3d::Identity();  ///< left camera matrix
  Eigen::Matrix<double, 5, 1> D1 =
      Eigen::Matrix<double, 5, 1>::Zero();           ///< left distortion (k1, k2, p1, p2, k3)
  Eigen::Matrix3d K2 = Eigen::Matrix3d::Identity();  ///< right camera matrix
  Eigen::Matrix<double, 5, 1> D2 = Eigen::Matrix<double, 5, 1>::Zero();  ///< right distortion
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< rotation left -> right: X_r = R X_l + T
  Eigen::Vector3d T = Eigen::Vector3d::Zero();      ///< translation left -> right, m
  Eigen::Matrix3d R1 =
      Eigen::Matrix3d::Identity();  ///< rectifying rotation of the left camera (x_rect = R1 x)
  Eigen::Matrix3d R2 = Eigen::Matrix3d::Identity();  ///< rectifying rotation of the right camera
  Eigen::Matrix<double, 3, 4> P1 =
      Eigen::Matrix<double, 3, 4>::Zero();  ///< rectified left projection
  Eigen::Matrix<double, 3, 4> P2 =
      Eigen::Matrix<double, 3, 4>::Zero();          ///< rectified right projection
  Eigen::Matrix4d Q = Eigen::Matrix4d::Identity();  ///< disparity-to-depth matrix
  double rms_px = 0;                                ///< stereo reprojection error, pixels
  int pairs_used = 0;  ///< image pairs whose corners were found in both images

  /// The rectified pair this calibration produces, with `table_from_left`
  /// the pose of the (unrectified) left camera in the table frame; the
  /// returned rig's left camera is the rectified one (rotated by R1).
  [[nodiscard]] api::StereoRig rectified_rig(
      const Eigen::Isometry3d& table_from_left = Eigen::Isometry3d::Identity()) const;
};

/// Inner chessboard corners in `image` (RGB or grey), refined to sub-pixel,
/// row by row as OpenCV orders them; nullopt when the board is not found.
/// Throws PerceptionError(kImageType) for an empty image or 2 or 4 channels.
[[nodiscard]] std::optional<std::vector<Eigen::Vector2f>> find_chessboard(
    const api::Image<std::uint8_t>& image, const ChessboardSpec& board);

/// Calibrates a stereo pair from image pairs of a chessboard (left, right).
/// Pairs where the board is not found in both images are skipped. Throws
/// PerceptionError: kImageSize when images differ in size, kImageType for an
/// image that is neither RGB nor grey, kBadOption when fewer than 3 pairs
/// show the board.
[[nodiscard]] StereoCalibration calibrate_stereo(
    const std::vector<std::pair<api::Image<std::uint8_t>, api::Image<std::uint8_t>>>& pairs,
    const ChessboardSpec& board);

/// Writes `c` as an OpenCV FileStorage file (YAML for .yml/.yaml, XML for
/// .xml). Throws PerceptionError(kIo) if it cannot be written.
void save_calibration(const StereoCalibration& c, const std::string& path);
/// Reads a file written by save_calibration (or by OpenCV's stereo_calib
/// sample with the same keys). Throws PerceptionError: kCalibrationMissing
/// for a missing file or key, kCalibrationInconsistent for matrices of the
/// wrong size, a non-positive image size or focal length, or rectified
/// projections that do not share their rows.
[[nodiscard]] StereoCalibration load_calibration(const std::string& path);

/// Rectifies raw stereo pairs with the maps of one calibration.
class Rectifier {
 public:
  /// Builds the maps. Throws PerceptionError(kCalibrationInconsistent) for a
  /// calibration with a non-positive image size.
  explicit Rectifier(const StereoCalibration& c);
  ~Rectifier();
  Rectifier(Rectifier&&) noexcept;
  Rectifier& operator=(Rectifier&&) noexcept;
  Rectifier(const Rectifier&) = delete;
  Rectifier& operator=(const Rectifier&) = delete;

  /// Rectified images of a raw pair (bilinear). Throws PerceptionError:
  /// kImageSize if a raw image is not the calibrated size or they differ,
  /// kImageType if their channel counts differ or are not 1 or 3.
  void rectify(const api::Image<std::uint8_t>& left, const api::Image<std::uint8_t>& right,
               api::Image<std::uint8_t>& left_out, api::Image<std::uint8_t>& right_out) const;
  /// Rectified pixel of a raw left pixel (u, v).
  [[nodiscard]] Eigen::Vector2d rectify_left_point(const Eigen::Vector2d& raw) const;
  /// Rectified pixel of a raw right pixel.
  [[nodiscard]] Eigen::Vector2d rectify_right_point(const Eigen::Vector2d& raw) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Reads an image file (JPEG, PNG, ...) as RGB, or grey
/// when `grey`. Throws PerceptionError(kIo) if it cannot be read.
[[nodiscard]] api::Image<std::uint8_t> read_image(const std::string& path, bool grey = false);
/// Writes an RGB or grey image (format from the extension). Throws PerceptionError(kIo).
void write_image(const api::Image<std::uint8_t>& image, const std::string& path);

}  // namespace pbd::perception
