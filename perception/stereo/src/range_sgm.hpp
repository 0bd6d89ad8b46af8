#pragma once

// Private: semi-global matching over a narrow, fixed band of disparities
// (the depth range's), for StereoDepth's Matcher::kRangeSgm.
//
// Why not OpenCV's StereoSGBM: its cost per pixel hardly depends on the number
// of disparities at this size (measured with OpenCV 4.6 at 280x200: the 3-way
// mode over 16 disparities still costs 0.55x the default SGBM over 48), so a
// narrow range alone cannot bring the depth pipeline to half the default's
// time. Here every pass is a loop over the band's disparities, of a size the
// compiler knows, that it vectorises (16-bit costs; an AVX2 clone where the
// CPU has it), and the rows are matched in stripes on OpenCV's threads.
//
// OpenCV's SGBM, step by step, with its block size 1: Birchfield-Tomasi's
// sampling-insensitive difference of the x-derivative image clamped to
// +-prefilter_cap, plus a quarter of that of the intensities; paths from the
// left, the right and above (the diagonals of OpenCV's 5-path mode made the
// training scenes' depth worse and the pipeline about 15% slower); winner-takes-all with
// the uniqueness margin; a parabola through the neighbours for sub-pixel
// disparity; a left-right check against the right image's disparities taken
// from the same sums. Output as OpenCV's: CV_16S, disparity x 16,
// (min_d - 1) x 16 where no disparity is valid.

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace pbd::perception::detail {

struct RangeSgmParams {
  int min_d = 0;               ///< smallest disparity searched, px
  int num_d = 16;              ///< disparities searched, > 0
  int p1 = 8;                  ///< penalty of a one-pixel disparity step
  int p2 = 32;                 ///< penalty of a larger step, >= p1
  int uniqueness_percent = 0;  ///< best cost must beat every non-neighbour by this margin, %
  int prefilter_cap = 31;      ///< clamp of the x-derivative, 1-63
  /// Horizontal stripes matched in parallel (OpenCV's threads), each
  /// starting the paths from above a few rows early; the output does not
  /// depend on how many threads run.
  int stripes = 2;
  int lr_max_diff =
      1;  ///< left-right check against the right disparity of the same sums, px; < 0: off
};

/// One image size and band; keeps its buffers between frames (no allocation
/// per frame after the first). Not thread-safe.
class RangeSgm {
 public:
  /// Throws std::invalid_argument on a non-positive size or band, or penalties
  /// whose path costs could overflow 16 bits (the caller checks options first).
  RangeSgm(int width, int height, const RangeSgmParams& params);
  /// `left`, `right`: CV_8UC1 of the constructor's size; `disp` becomes CV_16S.
  void compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& disp);

  /// One stripe's buffers (range_sgm.cpp's sweep reads and writes them).
  // NOLINTNEXTLINE(bugprone-reserved-identifier): clang-tidy 14 flags the
  // parameter (__i0) of the implicit copy constructor, not pbd's code.
  struct Buffers {
    int w = 0, h = 0;
    RangeSgmParams p;
    /// int16 per pixel in the path buffers: the band plus a sentinel either side, padded.
    int slot = 0;
    // One row of each image: x-derivative and intensity with their
    // Birchfield-Tomasi half-sample minimum and maximum; the right image's
    // columns reversed (and padded by the band), so that a left pixel's band
    // is contiguous.
    std::vector<std::int16_t> tmp, lf, lf_min, lf_max, lraw, lraw_min, lraw_max;
    std::vector<std::int16_t> rf, rf_min, rf_max, rraw, rraw_min, rraw_max;
    std::vector<std::int16_t> cost;  // one row: w x num_d
    std::vector<std::int16_t> sum;   // one row: w x num_d, the paths' sum
    std::vector<std::int16_t> up[2],
        up_min[2];  // the path from above: previous and current row, w slots each
    std::vector<std::int16_t> right_cost,
        right_disp;                   // one row: the right image's least sum and its disparity
    std::vector<std::int16_t> along;  // two slots: the row path's previous and current pixel
    std::vector<std::int16_t> zero;   // one slot of zeros: the path before the image's edge
  };

 private:
  std::vector<Buffers> stripes_;
};

}  // namespace pbd::perception::detail
