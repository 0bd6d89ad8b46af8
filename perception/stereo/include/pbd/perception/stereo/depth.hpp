#pragma once

// Disparity and depth from a rectified stereo pair (Ogawara et al. §5.1:
// 280x200 depth, valid range 510-1010 mm). Semi-global matching over only
// the disparities of the valid range (our own, vectorised for that narrow
// band, by default; OpenCV's StereoSGBM as an option) or block matching
// (StereoBM) as an option; left-right consistency; speckle filtering;
// disparity -> depth with range gating. No OpenCV types in this header.

#include <cstddef>
#include <memory>

#include "pbd/api/camera.hpp"
#include "pbd/api/image.hpp"

namespace pbd::perception {

/// Which matcher computes disparity.
enum class Matcher {
  kSemiGlobal =
      0,  ///< OpenCV's StereoSGBM with the options below (3-way mode unless three_way is false)
  kBlock = 1,  ///< StereoBM (grey), block_size >= 5
  /// StereoSGBM::create(0, n) with every other parameter at OpenCV's default
  /// (n: the least multiple of 16 that covers the range): the baseline the
  /// evaluation and benchmarks compare with. Ignores the matching options.
  kOpenCvDefault = 2,
  /// Semi-global matching written for the range's narrow band of
  /// disparities (perception/stereo/src/range_sgm.hpp): OpenCV's SGBM cost and
  /// steps with a pixel-wise cost (block_size and three_way unused), paths
  /// from the left, right and above, its own left-right check, a 3x3 median;
  /// rows in two stripes on OpenCV's threads (the same result on any number
  /// of threads).
  kRangeSgm = 3,
};

/// Depth settings. Defaults are tuned on training scenes of the renderer
/// (seeds below 1000).
struct DepthOptions {
  Matcher matcher = Matcher::kRangeSgm;
  double min_range_m = 0.51;  ///< nearest valid depth, m (the paper: 510 mm)
  double max_range_m = 1.01;  ///< farthest valid depth, m (the paper: 1010 mm)
  int block_size =
      3;  ///< matching window, pixels, odd (kSemiGlobal 1-11, kBlock 5-51; kRangeSgm: 1 always)
  int p1 = 0;  ///< SGM small-jump penalty; 0: 12 for kRangeSgm, 8 * block_size^2 for kSemiGlobal
  int p2 = 0;  ///< SGM large-jump penalty; 0: 16 for kRangeSgm (at most 2000), 32 * block_size^2
               ///< for kSemiGlobal
  int uniqueness_percent = 15;  ///< best cost must beat the second best by this margin, %
  /// Left-right consistency tolerance, pixels; < 0 turns the check off
  /// (kRangeSgm: also its check against the right disparities of its own sums).
  int lr_max_diff_px = 1;
  int speckle_window_px = 80;  ///< blobs of fewer pixels are removed; 0 turns speckle filtering off
  int speckle_range_px = 2;    ///< disparity variation within one blob, pixels
  int prefilter_cap = 63;      ///< clamp of the x-derivative prefilter
  bool three_way = true;       ///< SGBM's parallel 3-way mode (false: full 5-direction SGBM)
};

/// Disparity and depth of one rectified pair, in the left camera.
struct DepthFrame {
  api::DisparityImage disparity;  ///< pixels, NaN where invalid or out of range
  /// z along the left optical axis, m; NaN where invalid or nearer than the
  /// range; +infinity where a match lies beyond the range (nothing there within it).
  api::DepthImage depth;
  std::size_t valid = 0;  ///< pixels with a valid depth
};

/// Computes depth for one rectified rig. Keeps OpenCV's matcher and buffers
/// between frames: not thread-safe, one per stream.
class StereoDepth {
 public:
  /// Throws PerceptionError: kCalibrationInconsistent if `rig` is not a
  /// rectified pair (equal intrinsics, right camera a pure +x translation)
  /// or has a non-positive size, focal length or baseline; kBadOption for
  /// options out of range (block size, range with min >= max or min <= 0).
  explicit StereoDepth(const api::StereoRig& rig, DepthOptions options = {});
  ~StereoDepth();
  StereoDepth(StereoDepth&&) noexcept;
  StereoDepth& operator=(StereoDepth&&) noexcept;
  StereoDepth(const StereoDepth&) = delete;
  StereoDepth& operator=(const StereoDepth&) = delete;

  /// Depth of a rectified pair (RGB or grey). Throws PerceptionError:
  /// kImageSize if the images differ from each other or from the rig,
  /// kImageType if their channel counts differ or are not 1 or 3,
  /// kNoValidDisparity if no pixel has a valid depth (`out` is filled first).
  void compute(const api::Image<std::uint8_t>& left, const api::Image<std::uint8_t>& right,
               DepthFrame& out);
  [[nodiscard]] DepthFrame compute(const api::Image<std::uint8_t>& left,
                                   const api::Image<std::uint8_t>& right);

  /// Smallest disparity searched, pixels.
  [[nodiscard]] int min_disparity() const noexcept;
  /// Number of disparities searched (a multiple of 16).
  [[nodiscard]] int num_disparities() const noexcept;
  [[nodiscard]] const api::StereoRig& rig() const noexcept;
  [[nodiscard]] const DepthOptions& options() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Throws PerceptionError(kCalibrationInconsistent) naming the field unless
/// `rig` is a rectified pair with a positive size, focal length and baseline.
void check_rectified(const api::StereoRig& rig);

}  // namespace pbd::perception
