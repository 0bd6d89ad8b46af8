#pragma once

// Figures of merit against the renderer's ground truth (pbd-eval stereo and
// the tests): disparity bad-pixel rate and depth error, segmentation IoU,
// occupied-voxel agreement. Plain C++; the ground truth comes as images and
// point sets so that this header needs neither sim nor OctoMap.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pbd/api/camera.hpp"
#include "pbd/api/image.hpp"
#include "pbd/perception/stereo/depth.hpp"

namespace pbd::perception {

/// Depth accuracy of one frame (or of several, added with operator+=).
struct DepthScore {
  std::size_t truth_pixels = 0;  ///< pixels whose true depth is in the valid range
  std::size_t estimated = 0;     ///< of those, pixels with an estimate
  std::size_t bad = 0;           ///< of those, estimates more than the threshold off in disparity
  double abs_depth_error_sum_m = 0;  ///< sum of |z - z_true| over the estimates, m
  std::size_t spurious = 0;          ///< estimates where the truth is out of range or absent

  /// estimated / truth_pixels.
  [[nodiscard]] double density() const noexcept {
    return truth_pixels ? double(estimated) / double(truth_pixels) : 0;
  }
  /// bad / estimated: the bad-pixel rate of the estimates.
  [[nodiscard]] double bad_rate() const noexcept {
    return estimated ? double(bad) / double(estimated) : 0;
  }
  /// (bad + missing) / truth_pixels: missing estimates counted as bad.
  [[nodiscard]] double bad_rate_all() const noexcept {
    return truth_pixels ? double(bad + truth_pixels - estimated) / double(truth_pixels) : 0;
  }
  /// Mean absolute depth error of the estimates, mm.
  [[nodiscard]] double mean_abs_error_mm() const noexcept {
    return estimated ? 1000 * abs_depth_error_sum_m / double(estimated) : 0;
  }
  DepthScore& operator+=(const DepthScore& o) noexcept;
};

/// Scores `estimate` against the true left depth `truth` (m, NaN where
/// nothing) of a rectified `rig`: truth pixels are those with a true depth in
/// [min_range_m, max_range_m]; an estimate is bad when its disparity is more
/// than `threshold_px` from the true disparity.
[[nodiscard]] DepthScore score_depth(const DepthFrame& estimate, const api::DepthImage& truth,
                                     const api::StereoRig& rig, double min_range_m,
                                     double max_range_m, double threshold_px = 2.0);

/// Intersection over union of two masks (non-zero = in); 0 when both are empty.
[[nodiscard]] double mask_iou(const api::ImageGray8& a, const api::ImageGray8& b);

/// Mask (255) of the pixels of `labels` equal to `id`.
[[nodiscard]] api::ImageGray8 label_mask(const api::LabelImage& labels, std::uint16_t id);

/// Agreement of two sets of voxels (integer grid coordinates).
struct VoxelAgreement {
  std::size_t estimated = 0;  ///< voxels in the estimate
  std::size_t truth = 0;      ///< voxels in the truth
  std::size_t matched = 0;    ///< estimated voxels within `tolerance` voxels of a true one
  std::size_t recalled = 0;   ///< true voxels within `tolerance` voxels of an estimated one
  [[nodiscard]] double precision() const noexcept {
    return estimated ? double(matched) / double(estimated) : 0;
  }
  [[nodiscard]] double recall() const noexcept {
    return truth ? double(recalled) / double(truth) : 0;
  }
};

/// Compares voxel sets; `tolerance` 0 counts exact matches, 1 also the 26 neighbours.
[[nodiscard]] VoxelAgreement compare_voxels(const std::vector<Eigen::Vector3i>& estimated,
                                            const std::vector<Eigen::Vector3i>& truth,
                                            int tolerance);

}  // namespace pbd::perception
