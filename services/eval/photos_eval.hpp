#pragma once

// pbd-eval photos: CCH localisation and colour recognition on real colour
// photographs. Each annotated pair (data/photos/opencv_samples.json) is a
// model photograph, where a person marked object boxes by hand, and a scene
// photograph of the same objects from another viewpoint, whose true
// positions come from the pair's published ground truth (the Oxford
// graffiti pair's homography, the Middlebury Aloe pair's disparity map),
// not from pbd. A CCH model (palette by k-means over the model photograph)
// is learnt from each box and localised in the scene photograph by the
// scanned vote matrix, with search windows of several sizes around the
// box's (the viewpoint change foreshortens the objects); the error is in
// scene pixels (no metric scale is known for these photographs, so no mm).

#include <string>
#include <vector>

namespace pbd::eval {

/// What the photographs evaluation reads.
struct PhotoEvalOptions {
  std::string
      annotations;  ///< annotation file (JSON); empty: <data dir>/photos/opencv_samples.json
  std::string images_dir =
      "/usr/share/doc/opencv-doc/examples/data";  ///< where the photographs are (Debian's
                                                  ///< opencv-doc)
  int colours = 10;                               ///< k-means palette size (1-16)
  double grow_fraction =
      0.6;       ///< perception::localise()'s region-growing threshold (the objects evaluation's)
  int step = 2;  ///< scan step, pixels of the shrunk image
  /// Search windows: the model box's size times each of these
  /// (perception::localise_over_scales), sqrt(2) steps over a factor 2
  /// either way: a viewpoint change foreshortens the object.
  std::vector<double> scales{0.5, 0.71, 1.0, 1.41, 2.0};
  std::string
      pictures_dir;  ///< when set: vote matrices with the localisation, and the boxes, as PNG
};

/// One annotated object's result.
struct PhotoObjectResult {
  std::string pair;     ///< pair name
  std::string object;   ///< object name
  double box_px = 0;    ///< the model box's diagonal, model pixels
  double error_px = 0;  ///< |localised - true| in the scene photograph, pixels at full resolution
  double window_scale = 1;         ///< the winning search window's width over the model box's
  double box_window_error_px = 0;  ///< the baseline: error_px with the model box's window alone
  std::string recognised;          ///< nearest model's label for the object's true scene region
  /// Truth check: mean absolute RGB difference (0-255) between the model
  /// box's pixels and the scene pixels the ground truth maps them to, and
  /// the same with the mapping shifted by a quarter box (a wrong truth shows
  /// as no smaller than the shifted one).
  double truth_residual = 0;
  double shifted_residual = 0;
};

/// Runs the evaluation. Throws api::InputError for an unreadable or bad
/// annotation file, PerceptionError for unreadable photographs.
[[nodiscard]] std::vector<PhotoObjectResult> evaluate_photos(const PhotoEvalOptions& options);

/// pbd-eval photos: runs evaluate_photos() and prints per-object and overall figures; returns 0.
int eval_photos(const PhotoEvalOptions& options);

}  // namespace pbd::eval
