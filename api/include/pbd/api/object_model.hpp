#pragma once

// What the detailed analysis at an attention point learns about the object a
// hand takes (Ogawara et al. §3.2 and §3.4; Ekvall & Kragic §IV.B). Filled by
// perception (the object-model issue); carried by task models.

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace pbd::api {

/// Number of hue bins of an object's hue histogram (Ogawara et al. §3.4).
inline constexpr int kHueBins = 12;

/// Colour co-occurrence histogram (Ekvall & Kragic §IV.B.1): how often a pair
/// of pixels with quantised colours (i, j) lies within `max_distance_px`.
struct ColourCooccurrence {
  /// Quantisation palette: one RGB colour per cluster, each component in [0, 1].
  std::vector<Eigen::Vector3d> palette;
  /// Pair counts, row-major `palette.size()` x `palette.size()`, normalised
  /// to sum 1 (empty when there is no CCH).
  std::vector<double> counts;
  double max_distance_px = 10.0;  ///< d_max; the paper's cross-validated value is 10
};

/// The model of one object seen at an attention point.
struct ObjectModel {
  /// Identifier of the object within its task model ("obj0", "cup-1", ...):
  /// what HandAction::object refers to. Non-empty.
  std::string id;
  /// Class label from recognition ("cup", "plate"), or "unknown".
  std::string label;
  /// Shape histogram: matching likelihood against every template, in the
  /// order of `shape_templates` (Ogawara et al. Table 3). May be empty.
  std::vector<double> shape_histogram;
  /// Template names the shape histogram's bins belong to; same size as
  /// shape_histogram.
  std::vector<std::string> shape_templates;
  /// 12-bin hue histogram over the object's saturated pixels, normalised
  /// (sums to 1, or all zero when not measured).
  std::array<double, kHueBins> hue_histogram{};
  /// Colour co-occurrence histogram.
  ColourCooccurrence cch;
  /// Size of the object's bounding box along the table frame's x, y, z, m (>= 0).
  Eigen::Vector3d dimensions = Eigen::Vector3d::Zero();
};

}  // namespace pbd::api
