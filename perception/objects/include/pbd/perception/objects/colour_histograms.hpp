#pragma once

// Colour features of an object region and where an object is in an image:
// the 12-bin hue histogram (Ogawara et al. §3.4), colour co-occurrence
// histograms (CCH) over a k-means colour palette, the scanned-window vote
// matrix of histogram-intersection votes, localisation from the vote matrix
// and the screen-to-table homography of four correspondences (Ekvall &
// Kragic §IV.B, eq. 4). Plain C++ (no OpenCV), images as api::Image.
//
// Pixel coordinates: u is the column, v the row, (0, 0) the top-left
// pixel's centre, as in api/image.hpp.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "pbd/api/image.hpp"
#include "pbd/api/object_model.hpp"

namespace pbd::perception {

/// Which pixels of a region count for its hue histogram.
struct HueOptions {
  double min_saturation = 0.25;  ///< HSV saturation in [0, 1] a pixel needs to count
  double min_value = 0.15;       ///< HSV value (max of R, G, B) in [0, 1] a pixel needs to count
};

/// 12-bin hue histogram of the pixels of `image` (RGB, 3 channels) where
/// `mask` (1 channel, same size) is non-zero and whose saturation and value
/// pass `options`: bin b holds hues in [30 b, 30 (b + 1)) degrees (red at 0).
/// Normalised to sum 1. Throws PerceptionError kImageType (not RGB / mask not
/// 1 channel / empty), kImageSize (sizes differ), kBadOption (thresholds
/// outside [0, 1]), kEmptyRegion (no mask pixel) or kNoSaturatedPixels (no
/// region pixel passes the thresholds).
[[nodiscard]] std::array<double, api::kHueBins> hue_histogram(const api::ImageRgb8& image,
                                                              const api::ImageGray8& mask,
                                                              const HueOptions& options = {});

/// A colour palette by k-means (k-means++ seeding, Lloyd iterations) over
/// the pixels of `images[i]` inside `masks[i]` (an empty mask: all pixels);
/// colours RGB in [0, 1], `colours` of them, deterministic for `seed`. At most
/// `max_samples` pixels (drawn evenly) are clustered. Throws PerceptionError
/// kBadOption (colours not 1-32, images and masks of different counts),
/// kImageType / kImageSize as hue_histogram(), kEmptyRegion (fewer pixels than colours).
[[nodiscard]] std::vector<Eigen::Vector3d> kmeans_palette(
    const std::vector<const api::ImageRgb8*>& images,
    const std::vector<const api::ImageGray8*>& masks, int colours, std::uint64_t seed,
    int iterations = 20, std::size_t max_samples = 40000);

/// Index of the nearest palette colour (Euclidean RGB) for each pixel of an
/// RGB image, into `out` (1 channel, resized; no allocation once sized).
/// Throws PerceptionError kImageType, kBadOption (palette empty or over 255 colours).
void quantise(const api::ImageRgb8& image, const std::vector<Eigen::Vector3d>& palette,
              api::ImageGray8& out);

/// CCH of a region (Ekvall & Kragic §IV.B.1): counts of ordered pixel pairs
/// (p, q), p != q, both inside `mask`, |p - q| <= max_distance_px, by their
/// palette colours (i, j) = (colour of p, colour of q); normalised to sum 1.
/// Throws as quantise() and hue_histogram(), kBadOption if max_distance_px is
/// not in [1, 50], kEmptyRegion if the region has no pixel pair.
[[nodiscard]] api::ColourCooccurrence region_cch(const api::ImageRgb8& image,
                                                 const api::ImageGray8& mask,
                                                 const std::vector<Eigen::Vector3d>& palette,
                                                 double max_distance_px = 10.0);

/// Histogram intersection sum_ij min(a_ij, b_ij) of two normalised CCHs
/// (1 for equal ones, 0 for disjoint ones). Throws PerceptionError kBadOption
/// if their sizes differ.
[[nodiscard]] double cch_intersection(const api::ColourCooccurrence& a,
                                      const api::ColourCooccurrence& b);

/// The search window and its scan.
struct ScanOptions {
  int window_width = 40;   ///< search window width, pixels (>= 1)
  int window_height = 40;  ///< search window height, pixels (>= 1)
  int step = 4;            ///< distance between window positions, pixels (>= 1)
};

/// Votes of every window position: cell (c, r) is the window with its
/// top-left pixel at (c * step, r * step). A window's CCH counts the pairs
/// (p, q) with p inside the window and q anywhere in the image within d_max
/// of p (so that it is a sum of per-pixel terms and integral images apply);
/// normalised to sum 1, its vote is its intersection with the model's CCH.
struct VoteMatrix {
  int cols = 0;  ///< window positions along u
  int rows = 0;  ///< window positions along v
  ScanOptions scan;
  std::vector<double> votes;  ///< row-major rows x cols, each in [0, 1]
  /// Vote of cell (c, r); no bounds check.
  [[nodiscard]] double at(int c, int r) const noexcept {
    return votes[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) +
                 static_cast<std::size_t>(c)];
  }
  /// Centre of cell (c, r)'s window, pixels.
  [[nodiscard]] Eigen::Vector2d window_centre(int c, int r) const noexcept {
    return {c * scan.step + (scan.window_width - 1) / 2.0,
            r * scan.step + (scan.window_height - 1) / 2.0};
  }
};

/// Scans images with a search window for objects given by their CCHs over
/// one palette. The vote matrix is computed incrementally: per-pixel counts
/// of neighbour colours from row prefix sums, then one integral image per
/// colour pair, so each window costs palette^2 * 4 look-ups whatever its
/// size. Keeps its buffers between calls (no allocation once sized for an
/// image size), so one scanner must not be used by two threads at once.
class CchScanner {
 public:
  /// Throws PerceptionError kBadOption for an empty palette or one of over
  /// 16 colours, a max_distance_px outside [1, 50] or a non-positive window size or step.
  CchScanner(std::vector<Eigen::Vector3d> palette, double max_distance_px = 10.0,
             ScanOptions scan = {});

  /// Prepares the integral images of `image` (RGB); after it, votes() for
  /// any model is cheap. With `mask` (1 channel, the image's size), only
  /// its non-zero pixels count, as a pair's pixel and as its neighbour: the
  /// scan sees only the object regions (a window over none of them votes 0).
  /// Throws PerceptionError kImageType, kImageSize if the image is smaller
  /// than the window or the mask's size differs.
  void set_image(const api::ImageRgb8& image, const api::ImageGray8* mask = nullptr);
  /// Vote matrix of `model` (a CCH over this scanner's palette) over the last
  /// set_image(), into `out`. Throws PerceptionError kBadOption if the
  /// model's size does not fit the palette, or no image was set.
  void votes(const api::ColourCooccurrence& model, VoteMatrix& out) const;
  /// The baseline: every window's CCH counted afresh from its pixels and
  /// their neighbours (same definition, same votes up to rounding). For
  /// tests and the benchmark.
  void votes_naive(const api::ColourCooccurrence& model, VoteMatrix& out) const;

  /// Changes the search window (e.g. to each object's expected size); the
  /// integral images of the last set_image() stay valid. Throws as the constructor.
  void set_scan(const ScanOptions& scan);

  [[nodiscard]] const std::vector<Eigen::Vector3d>& palette() const noexcept { return palette_; }
  [[nodiscard]] double max_distance_px() const noexcept { return max_distance_; }
  [[nodiscard]] const ScanOptions& scan() const noexcept { return scan_; }
  /// Size of the last set_image()'s image, pixels (0 before the first).
  [[nodiscard]] int image_width() const noexcept { return index_.width; }
  [[nodiscard]] int image_height() const noexcept { return index_.height; }

 private:
  void check_model(const api::ColourCooccurrence& model, VoteMatrix& out) const;
  static constexpr std::uint8_t kOutside =
      255;  // index_ of a pixel outside set_image()'s mask (palettes have <= 16 colours)

  std::vector<Eigen::Vector3d> palette_;
  double max_distance_;
  ScanOptions scan_;
  std::vector<int> half_width_;           // disc half-width per row offset dy + radius
  api::ImageGray8 index_;                 // quantised image
  std::vector<std::int32_t> row_prefix_;  // per colour, per row, padded prefix counts
  std::vector<std::int32_t>
      neighbours_;                      // per colour, per pixel: pixels of that colour in its disc
  std::vector<std::int32_t> integral_;  // (h + 1) x (w + 1) x palette^2 integral images
};

/// Where an object is, from its vote matrix.
struct Localisation {
  Eigen::Vector2d pixel =
      Eigen::Vector2d::Zero();  ///< vote-weighted mean of the grown cells' window centres, pixels
  double peak_vote = 0;         ///< strongest cell's vote
  double background_vote = 0;   ///< the matrix's median vote (the background's level)
  int cells = 0;                ///< cells in the grown region
};

/// Localisation (Ekvall & Kragic §IV.B.3): grows a 4-connected region of
/// cells from the strongest one over cells whose vote is at least
/// median + grow_fraction * (peak - median) (the median vote is the
/// background's level), and takes the vote-weighted mean of their
/// window centres. Throws PerceptionError kBadOption for an empty matrix or
/// grow_fraction outside (0, 1].
[[nodiscard]] Localisation localise(const VoteMatrix& votes, double grow_fraction = 0.5);

/// Localisation with search windows of several sizes, for an object whose
/// image size is not known (a viewpoint change foreshortens it, distance
/// scales it): `window`'s width and height times each of `scales` (rounded,
/// clamped to 1 and the image's size; step as `window`'s), the vote matrix
/// of each over the scanner's last set_image(), localise() of each; the
/// window whose peak stands highest above its matrix's background level
/// wins, (peak - median) / (1 - median) (intersections of normalised CCHs
/// lie in [0, 1] for any window size, but larger windows average more of
/// the image and raise every vote, the background's too). Its vote matrix
/// goes to `votes`; the scanner keeps the winning window. Throws
/// PerceptionError kBadOption for no scale or a scale that is not positive,
/// and what CchScanner::set_scan(), votes() and localise() throw.
[[nodiscard]] Localisation localise_over_scales(CchScanner& scanner,
                                                const api::ColourCooccurrence& model,
                                                const ScanOptions& window,
                                                const std::vector<double>& scales,
                                                double grow_fraction, VoteMatrix& votes);

/// Homography H (3x3, H(2, 2) = 1) with H * (screen_i, 1) ~ (table_i, 1) for
/// four correspondences of screen pixels and table-plane points (eq. 4).
/// Throws PerceptionError kBadOption if the points are degenerate (three in a line).
[[nodiscard]] Eigen::Matrix3d homography_from_points(const std::array<Eigen::Vector2d, 4>& screen,
                                                     const std::array<Eigen::Vector2d, 4>& table);
/// H applied to a screen point: the table-plane point, in the units of the correspondences.
[[nodiscard]] Eigen::Vector2d apply_homography(const Eigen::Matrix3d& h,
                                               const Eigen::Vector2d& screen);

}  // namespace pbd::perception
