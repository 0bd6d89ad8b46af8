#pragma once

// The detailed analysis at an attention point (Ogawara et al. §3.2, §3.4;
// Ekvall & Kragic §IV.B): the rough analysis of the glove stream says when
// and where a hand is about to grasp; this turns the stereo pair taken just
// before it into the model of the object there. Depth -> table removal ->
// the object region nearest the hand -> its position and extent, 12-bin hue
// histogram, shape histogram by 3D template matching against every
// template, colour co-occurrence histogram -> recognition against the
// object library -> an api::ObjectModel, plus the pictures a person looks at
// (mask, histograms, vote matrix) as PNG files.
//
// The object library (stored models to label against) is trained from
// labelled views (train_object_library); the service trains it at startup
// from seeded renders (services/perception/object_library.hpp).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pbd/api/camera.hpp"
#include "pbd/api/image.hpp"
#include "pbd/api/object_model.hpp"
#include "pbd/api/objects.hpp"
#include "pbd/api/result.hpp"
#include "pbd/perception/error/error.hpp"
#include "pbd/perception/objects/colour_histograms.hpp"
#include "pbd/perception/objects/object_recognition.hpp"
#include "pbd/perception/objects/template_matching.hpp"
#include "pbd/perception/scene/table.hpp"
#include "pbd/perception/stereo/depth.hpp"

namespace pbd::perception {

/// One labelled training view: the pixels of `mask` (1 channel, 255 on the
/// object) of image `image` (an index into the images given with it) show
/// an object of catalogue name `label`.
struct TrainingView {
  std::size_t image = 0;
  api::ImageGray8 mask;
  std::string label;
  /// The view's shape histogram (shape_matches() of the object's depth
  /// region: likelihoods, m, in the order of `shape_templates`), or empty
  /// (colour only: a view with too few depth points).
  std::vector<double> shape_histogram;
  std::vector<std::string> shape_templates;  ///< template names, one per bin of shape_histogram
};

/// How the object library is trained.
struct ObjectLibraryOptions {
  int colours = 10;           ///< k-means palette size (1-16)
  std::uint64_t seed = 5000;  ///< k-means seed
  DescribeOptions describe;   ///< hue thresholds and the CCH's d_max
  /// "Unknown" threshold: this factor times the largest distance of a
  /// training view to its own label's model (> 0).
  double unknown_factor = 0.5;
  double min_margin = 2.0;  ///< RecognitionOptions::min_margin (>= 1)
  /// Weights of the recognition distance (model_distance()); its thresholds
  /// are set by training.
  RecognitionOptions distance;
};

/// Stored object models and the palette their CCHs are over.
struct ObjectLibrary {
  std::vector<Eigen::Vector3d> palette;  ///< RGB in [0, 1]
  ObjectRecogniser recogniser;           ///< one model per label, thresholds set
  DescribeOptions describe;              ///< how candidates must be described to compare
  int views = 0;                         ///< training views it was built from
};

/// Trains a library from `views` of `images` (RGB, all the same size): a
/// palette over all views' object pixels, one averaged model per label
/// (shape histograms averaged over the views that have one), and the
/// "unknown" threshold from the training views' distances to their own
/// models. `exclude` names labels to leave out (tests of unknown objects).
/// Throws PerceptionError kBadOption (no view, a view's image index out of
/// range, options out of range) and what describe_region() throws.
[[nodiscard]] ObjectLibrary train_object_library(const std::vector<const api::ImageRgb8*>& images,
                                                 const std::vector<TrainingView>& views,
                                                 const ObjectLibraryOptions& options = {},
                                                 const std::vector<std::string>& exclude = {});

/// Settings of the attention-point analysis.
struct AttentionOptions {
  DepthOptions depth;
  TableOptions table;
  /// The nearest object region must come this close to the attention point
  /// (distance from the AP to the region's nearest point, each point standing
  /// for the segment up to 5 cm behind it along the horizontal line of sight,
  /// the unseen back of the object; vertical offsets weighted 0.3), m.
  double max_region_distance_m = 0.12;
  /// pbd-learning sets a before_grasp AP where the hand will close, a moment
  /// before it gets there, so the frame shows the hand on its way. When the
  /// frame shows the hand at the AP instead (a later frame), region pixels
  /// whose point lies within this of the AP are taken for the hand and left
  /// out of the mask and the histograms, m; 0 (the default) turns it off.
  double hand_radius_m = 0;
  /// With a hand at the AP, its forearm rises from it: region points higher
  /// than the AP's height minus this are left out too, m; < 0 (the default) turns it off.
  double hand_below_m = -1;
  /// The colour histograms are taken over the region's mask eroded by this
  /// many pixels (stereo fattens outlines with background), unless fewer than
  /// 50 pixels would be left; 0: the mask as it is.
  int erode_px = 2;
  /// Shape check of recognition (the distance, model_distance(), weighs the
  /// shape histogram lightly, RecognitionOptions::shape_weight; this checks
  /// the best template itself): an "unknown" answer becomes the best
  /// template's label when that label is one of the two nearest stored
  /// models and within this factor times the library's "unknown" distance
  /// (>= 1), or anywhere in the ranking within that distance ...
  double shape_relax = 3.0;
  /// ... and a match whose template's likelihood is more than this factor
  /// worse than the best template's is rejected as "unknown" (>= 1).
  double shape_veto = 2.0;
  /// An "unknown" answer also becomes the nearest stored model's
  /// label when that one is within shape_relax times the "unknown" distance,
  /// at most this fraction of the second nearest's distance (a clear
  /// winner, the ratio test of nearest-neighbour matching), and its
  /// template passes the shape veto. A weakly coloured object (the white
  /// cup: its hue histogram has few saturated pixels) lands a little beyond
  /// the distance threshold but far nearer its own model than any other.
  /// 0 turns it off.
  double clear_winner_ratio = 0.25;
  /// 3D template matching; 20 iterations (the template-matching test's
  /// setting) instead of 30: the same labels on the held-out scenes, less time.
  TemplateMatchOptions templates = [] {
    TemplateMatchOptions o;
    o.iterations = 20;
    return o;
  }();
  int max_template_points =
      250;  ///< region points 3D template matching uses (evenly subsampled), >= 10
  ScanOptions scan{24, 24, 4};  ///< CCH vote matrix search window (over the whole left image)
  double grow_fraction = 0.6;   ///< localise()'s region-growing threshold
};

/// Why an analysis gave no object model.
enum class AttentionFailure {
  kBadFrame =
      0,  ///< the frame is unusable (wrong size or type, no disparity, no table): FrameError-like
  kNoObject = 1,  ///< no object region near the attention point
};

/// A failed analysis.
struct AttentionError {
  AttentionFailure kind = AttentionFailure::kNoObject;
  ErrorCode code = ErrorCode::kEmptyRegion;  ///< kBadFrame: the perception error
  std::string message;                       ///< one line naming the problem
};

/// What one analysis found.
struct AttentionResult {
  /// The model: label (or "unknown"), hue histogram, CCH, shape histogram
  /// over every template (likelihood, m, lower is better) with their names,
  /// dimensions (table-frame bounding box of the region from the table plane up, m).
  /// `id` is left empty for the caller.
  api::ObjectModel model;
  /// Where the object stands: centre of its bottom face, table frame, m:
  /// the recognised label's template pose when recognised, else the centre
  /// of the region's bounding box on the table plane.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double yaw = 0;              ///< rotation about the table's z, rad (0 when unknown)
  double distance_m = 0;       ///< distance from the AP to the region's nearest (non-hand) point,
                               ///< vertical weighted 0.3, m
  ObjectRegion region;         ///< the chosen region (mask in the left image, extent, centroid)
  Recognition recognition;     ///< ranked distances to every stored label
  std::size_t best_shape = 0;  ///< index of the template with the best (lowest) likelihood
  /// Vote matrix of the recognised label's CCH model over the left image, and the
  /// localisation from it (empty / zero when "unknown").
  VoteMatrix votes;
  Localisation localisation;
  int regions = 0;  ///< object regions the frame had
};

/// File names (relative to the directory) write_attention_pictures() writes.
struct AttentionPictures {
  std::vector<std::string> files;
};

/// Analyses attention points of one rig. Keeps its depth matcher and
/// buffers, cloud, template matcher (templates sampled once) and CCH
/// scanner between calls; what still allocates per call is the
/// segmentation's TableScene (region masks), the region's points, the
/// result and PCL's k-d tree of the region. Not thread-safe: one per worker thread.
class AttentionAnalyser {
 public:
  /// `catalog` gives the templates, `library` the stored models (both
  /// copied). Throws PerceptionError: kCalibrationInconsistent for a rig
  /// that is not rectified, kBadOption for options out of range, an empty
  /// catalogue or library, or a stored shape histogram over other templates
  /// than the catalogue's.
  AttentionAnalyser(const api::StereoRig& rig, const api::ObjectCatalog& catalog,
                    ObjectLibrary library, const AttentionOptions& options = {});
  ~AttentionAnalyser();
  AttentionAnalyser(AttentionAnalyser&&) noexcept;
  AttentionAnalyser& operator=(AttentionAnalyser&&) noexcept;
  AttentionAnalyser(const AttentionAnalyser&) = delete;
  AttentionAnalyser& operator=(const AttentionAnalyser&) = delete;

  /// Analyses the rectified pair `left`, `right` (RGB, the rig's size) for
  /// the object nearest `ap_position` (the hand, table frame, m). A bad
  /// frame or no object near the AP is an AttentionError (never thrown).
  [[nodiscard]] api::Result<AttentionResult, AttentionError> analyse(
      const api::ImageRgb8& left, const api::ImageRgb8& right, const Eigen::Vector3d& ap_position);

  /// Writes the pictures of `result` into `dir` (created if missing):
  /// frame.png (the left image), mask.png, hue.png, cch.png, shape.png (the
  /// shape histogram as bars, best template darkest) and, when recognised,
  /// votes.png. Returns the file names. Throws PerceptionError kIo if a
  /// file cannot be written.
  [[nodiscard]] AttentionPictures write_pictures(const AttentionResult& result,
                                                 const api::ImageRgb8& left,
                                                 const std::string& dir) const;

  [[nodiscard]] const api::StereoRig& rig() const noexcept;
  [[nodiscard]] const ObjectLibrary& library() const noexcept;
  [[nodiscard]] const AttentionOptions& options() const noexcept;
  /// Catalogue names of the templates, in shape-histogram order.
  [[nodiscard]] const std::vector<std::string>& template_names() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The shape histogram as bars (one per template, `bar_width` pixels wide,
/// height proportional to 1 - likelihood / max likelihood, the best bar
/// darkest). Throws PerceptionError kBadOption for an empty histogram or bar_width/height < 1.
[[nodiscard]] api::ImageRgb8 shape_histogram_picture(const std::vector<double>& histogram,
                                                     int bar_width = 20, int height = 100);

}  // namespace pbd::perception
