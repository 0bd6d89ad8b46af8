#pragma once

// Recognition of an object region against stored object models by the mean
// square distance between their histograms (Ogawara et al. §3.4): the shape
// histogram of 3D template matching (template_matching.hpp, one likelihood
// per template), the 12-bin hue histogram and the colour co-occurrence
// histogram, each term weighted. Below a confidence threshold the answer is
// "unknown".

#include <string>
#include <vector>

#include "pbd/api/image.hpp"
#include "pbd/api/object_model.hpp"
#include "pbd/perception/objects/colour_histograms.hpp"

namespace pbd::perception {

/// Label recognition answers when no model is close enough.
inline constexpr const char* kUnknownLabel = "unknown";

/// How an object region is described.
struct DescribeOptions {
  HueOptions hue;
  double max_distance_px = 10.0;  ///< d_max of the CCH, pixels
};

/// The colour part of an object model for the region `mask` of `image`
/// (RGB): hue histogram (all zero when no pixel is saturated: a white or grey
/// object) and CCH over `palette`. `id` and `label` are left empty. Throws
/// PerceptionError as hue_histogram() and region_cch() (kEmptyRegion for an
/// empty region), but not kNoSaturatedPixels.
[[nodiscard]] api::ObjectModel describe_region(const api::ImageRgb8& image,
                                               const api::ImageGray8& mask,
                                               const std::vector<Eigen::Vector3d>& palette,
                                               const DescribeOptions& options = {});

/// Weights of the distance and the thresholds of "unknown".
struct RecognitionOptions {
  double hue_weight = 1.0;  ///< weight of the hue histogram's mean square distance (>= 0)
  double cch_weight = 1.0;  ///< weight of the CCH's squared distance (summed over its palette^2
                            ///< bins, divided by kHueBins; >= 0)
  /// Largest distance of an accepted match (>= 0); farther: "unknown".
  double max_distance = 0.01;
  /// Least ratio second-best / best distance of an accepted match (>= 1); closer: "unknown".
  double min_margin = 1.2;
  /// Weight of the shape histogram's mean square distance (>= 0; 0: colour
  /// alone). The term is left out when either model has no shape histogram.
  double shape_weight = 0.01;
  /// Unit the shape histogram's likelihoods are divided by before they are
  /// compared, m (> 0). A likelihood is a mean distance capped at 3
  /// M-estimator scales (TemplateMatchOptions::scale_m, 15 mm), so over this
  /// cap, 45 mm, every bin lies in [0, 1] as the hue histogram's bins do
  /// (they sum to 1): the two mean square terms are on one scale and
  /// shape_weight says how much a shape difference counts against a colour
  /// difference.
  double shape_scale_m = 0.045;
};

/// One stored model's distance to a candidate.
struct Match {
  std::string label;
  double distance = 0;  ///< weighted mean square distance, >= 0
};

/// Answer of recognition.
struct Recognition {
  std::string label;          ///< best match's label, or kUnknownLabel
  std::vector<Match> ranked;  ///< every stored label, nearest first
};

/// Weighted mean square distance between two models' shape histograms
/// (likelihoods divided by shape_scale_m, mean over the templates; left out
/// when either has none), hue histograms (mean over the 12 bins) and CCHs
/// (squared differences summed, divided by 12). Throws PerceptionError
/// kBadOption if their CCHs differ in size or both have shape histograms of
/// different sizes.
[[nodiscard]] double model_distance(const api::ObjectModel& a, const api::ObjectModel& b,
                                    const RecognitionOptions& options = {});

/// Stored object models (one per label: views of the same label are
/// averaged, the shape histogram over the views that have one) and
/// recognition against them.
class ObjectRecogniser {
 public:
  /// Throws PerceptionError kBadOption for negative max_distance or
  /// weights, min_margin < 1 or shape_scale_m <= 0.
  explicit ObjectRecogniser(RecognitionOptions options = {});
  /// Adds a training view of `model.label` (non-empty; else kBadOption;
  /// also for a CCH or shape histogram of another size than the label's
  /// earlier views').
  void add_view(const api::ObjectModel& model);
  /// Ranked matches and the label (or "unknown"). Throws PerceptionError
  /// kBadOption when no model is stored.
  [[nodiscard]] Recognition recognise(const api::ObjectModel& candidate) const;
  [[nodiscard]] const std::vector<api::ObjectModel>& models() const noexcept { return models_; }
  [[nodiscard]] const RecognitionOptions& options() const noexcept { return options_; }
  /// Changes the thresholds (checked as in the constructor).
  void set_options(const RecognitionOptions& options);

 private:
  RecognitionOptions options_;
  std::vector<api::ObjectModel> models_;  // running means
  std::vector<int> views_;
  std::vector<int> shape_views_;  // views with a shape histogram, per model
};

}  // namespace pbd::perception
