#pragma once

// pbd-eval objects: recognition and localisation of the catalogue's objects
// from their shape and colour features (shape histogram of 3D template
// matching, hue histogram, CCH: perception/object_recognition.hpp; CCH vote
// matrix and localisation, perception/colour_histograms.hpp) on held-out rendered scenes with
// clutter, a hand occluding part of the view and similar-coloured distractors. Training and
// held-out scenes come from disjoint seed ranges.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "pbd/perception/objects/colour_histograms.hpp"
#include "pbd/perception/objects/object_localisation.hpp"
#include "pbd/perception/objects/object_recognition.hpp"

namespace pbd::eval {

/// What objects evaluation renders and how it recognises.
struct ObjectEvalOptions {
  int train_scenes = 40;                  ///< training scenes (models and palette)
  std::uint64_t train_first_seed = 5000;  ///< their seeds: train_first_seed + i
  int test_scenes = 40;                   ///< held-out scenes
  std::uint64_t test_first_seed =
      9000;                           ///< their seeds: test_first_seed + i (disjoint from training)
  int width = 280;                    ///< image width, pixels
  int height = 200;                   ///< image height, pixels
  int colours = 10;                   ///< k-means palette size (1-16)
  int min_pixels = 300;               ///< least visible pixels of an object to be evaluated
  double occluder_probability = 0.5;  ///< chance of a hand and arm in a held-out scene
  perception::ScanOptions scan{24, 24, 4};  ///< search window (its size when not object_windows)
  // grow_fraction and window_fraction were chosen on validation scenes
  // (seeds 7000 on), disjoint from the held-out ones.
  /// Search window per object: window_fraction of its footprint diameter's
  /// image size at 0.75 m, 8-80 pixels.
  bool object_windows = true;
  double window_fraction = 0.5;
  double grow_fraction = 0.6;  ///< whole-image localisation's region-growing threshold (fraction of
                               ///< peak - median above the median)
  /// Whole-image localisation's search windows: the object's window times
  /// each of these (perception::localise_over_scales; {1}: that window alone).
  std::vector<double> window_scales{1.0};
  /// Localise in the stereo regions (perception::locate_object: the region
  /// with the strongest vote, placed by template matching) instead of
  /// through the whole image's votes and the homography alone.
  bool region_localisation = true;
  perception::ObjectLocalisationOptions localisation;
  /// "Unknown" threshold: this factor times the largest distance of a
  /// training view to its own label's model.
  double unknown_factor = 0.5;
  double min_margin = 2.0;  ///< RecognitionOptions::min_margin
  /// Recognition by shape + hue + CCH: every view's shape histogram by 3D
  /// template matching of the stereo depth under its mask (the attention
  /// analysis's settings); false: hue + CCH alone.
  bool shape = true;
  perception::RecognitionOptions
      distance;                 ///< weights of the distance (its thresholds are calibrated)
  bool print_failures = false;  ///< print every misrecognised view, every one placed over 20 mm off
                                ///< and every one in doubt
  /// When not empty: PNG pictures of the first `pictures` held-out views
  /// (scene, mask, vote matrix with the localisation, hue histogram, CCH) go to this folder.
  std::string pictures_dir;
  int pictures = 4;
  /// Also count how the regions of the stereo pipeline (depth + table
  /// segmentation) of each held-out scene are recognised, matched to true
  /// objects by mask IoU (region_localisation recognises them anyway: a
  /// region named another object loses a tie of votes).
  bool stereo_regions = true;
  double min_iou =
      0.5;  ///< least IoU of a stereo region with a true object's mask to count as that object
};

/// Figures of one run.
struct ObjectEvalResult {
  int train_views = 0;      ///< training object views
  double max_distance = 0;  ///< "unknown" distance threshold calibrated on training
  int test_views = 0;       ///< held-out object views
  int correct = 0;          ///< recognised with the right label
  int wrong = 0;            ///< recognised with a wrong label
  int unknown = 0;          ///< answered "unknown"
  int novel_views = 0;      ///< leave-one-label-out: held-out views whose label is not stored
  int novel_wrong = 0;      ///< ... given a (necessarily wrong) label
  std::vector<double>
      localisation_error_mm;  ///< per held-out view: |estimated - true| table position, mm
  std::vector<double>
      image_localisation_error_mm;  ///< ... of the whole image's votes through eq. 4 (the baseline)
  std::vector<double> homography_error_mm;     ///< ... of eq. 4 applied to the image of the true
                                               ///< mid-height centre (its own error)
  std::vector<double> mask_centroid_error_mm;  ///< ... of eq. 4 applied to the true mask's pixel
                                               ///< centroid (a perfect vote localisation)
  int from_region = 0;  ///< views placed from a stereo region (template matching)
  int from_image = 0;   ///< views placed from the whole image's votes (no region won)
  /// Per held-out view: whether locate_object() was sure of its position
  /// (ObjectLocation::sure(); false for the whole image's votes).
  std::vector<bool> localisation_sure;
  /// Views in doubt by reason, indexed by perception::LocationDoubt.
  std::array<int, static_cast<std::size_t>(perception::LocationDoubt::kOtherObject) + 1> doubts{};
  double localise_ms = 0;  ///< mean time of set_image + votes + localise per view, ms (the regions'
                           ///< recognition not counted)
  int region_views = 0;    ///< stereo regions matched to a true object (stereo_regions)
  int region_correct = 0;  ///< ... recognised with its label
  int region_wrong = 0;    ///< ... given another label
  int region_unknown = 0;  ///< ... answered "unknown"
  int region_unmatched = 0;  ///< stereo regions matching no single object (merged, hand, fragments)
  int region_unmatched_labelled = 0;  ///< ... given a label rather than "unknown"

  [[nodiscard]] double error_rate() const noexcept {
    return test_views ? double(wrong) / test_views : 0;
  }
  [[nodiscard]] double unknown_rate() const noexcept {
    return test_views ? double(unknown) / test_views : 0;
  }
  /// Fraction of localisation errors <= `mm`.
  [[nodiscard]] double localised_within(double mm) const noexcept {
    return fraction_within(localisation_error_mm, mm);
  }
  /// Localisation errors of the views whose position was sure (`sure`) or in doubt (!`sure`), mm.
  [[nodiscard]] std::vector<double> errors_where(bool sure) const {
    std::vector<double> out;
    for (std::size_t i = 0; i < localisation_error_mm.size() && i < localisation_sure.size(); ++i) {
      if (localisation_sure[i] == sure) out.push_back(localisation_error_mm[i]);
    }
    return out;
  }
  /// Fraction of `errors` <= `mm` (0 for none).
  [[nodiscard]] static double fraction_within(const std::vector<double>& errors,
                                              double mm) noexcept {
    if (errors.empty()) return 0;
    std::size_t n = 0;
    for (double e : errors) n += e <= mm ? 1 : 0;
    return double(n) / double(errors.size());
  }
};

/// Runs the evaluation. Throws what the renderer and perception throw on bad options.
[[nodiscard]] ObjectEvalResult evaluate_objects(const ObjectEvalOptions& options);

/// pbd-eval objects: runs evaluate_objects() and prints its figures; returns 0.
int eval_objects(const ObjectEvalOptions& options);

/// Median, 90th percentile and maximum of `v` (0 for an empty vector).
[[nodiscard]] std::vector<double> quantiles(std::vector<double> v);

}  // namespace pbd::eval
