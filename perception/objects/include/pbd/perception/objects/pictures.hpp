#pragma once

// Pictures of the object-model features a person can look at: the CCH vote
// matrix as a heat map, a region mask over its image, the hue histogram as
// bars and the CCH as a matrix. Plain RGB images; write them as PNG with
// write_image() (calibration.hpp).

#include <array>

#include "pbd/api/image.hpp"
#include "pbd/api/object_model.hpp"
#include "pbd/perception/objects/colour_histograms.hpp"
#include "pbd/perception/scene/table_map.hpp"

namespace pbd::perception {

/// The vote matrix at the scanned image's size (`width` x `height` pixels):
/// each pixel takes the vote of the cell whose window centre is nearest,
/// scaled from the lowest vote (black) to the peak (white) through red and yellow;
/// a green cross at `mark` when given (e.g. Localisation::pixel). Throws
/// PerceptionError kBadOption for an empty matrix or a non-positive size.
[[nodiscard]] api::ImageRgb8 vote_matrix_picture(const VoteMatrix& votes, int width, int height,
                                                 const Eigen::Vector2d* mark = nullptr);

/// `image` (RGB) with the pixels of `mask` (non-zero) tinted magenta and the
/// rest darkened. Throws PerceptionError kImageType / kImageSize.
[[nodiscard]] api::ImageRgb8 mask_picture(const api::ImageRgb8& image, const api::ImageGray8& mask);

/// The 12 hue bins as bars in their hue on white, `bar_width` pixels wide
/// each and at most `height` pixels high (the largest bin full height).
/// Throws PerceptionError kBadOption for bar_width < 1 or height < 1.
[[nodiscard]] api::ImageRgb8 hue_histogram_picture(
    const std::array<double, api::kHueBins>& histogram, int bar_width = 20, int height = 100);

/// The CCH as a palette x palette matrix of `cell`-pixel squares (grey level
/// = count relative to the largest, white = largest), with the palette colours
/// along the top row and left column. Throws PerceptionError kBadOption for an
/// empty CCH, a palette that does not fit it or cell < 1.
[[nodiscard]] api::ImageRgb8 cch_picture(const api::ColourCooccurrence& cch, int cell = 16);

/// The occupied voxels of `map` seen from above (top: x to the right, y
/// up, each column coloured by its highest occupied voxel, from dark blue at
/// the lowest to yellow at the highest) and from the front (below it: x to
/// the right, z up), `px_per_voxel` pixels a voxel, over the occupied
/// voxels' bounding box plus one voxel; a grey grid line every 10 cm of the
/// table frame. An empty map gives a 1 x 1 grey picture. Throws
/// PerceptionError kBadOption for px_per_voxel < 1 or a picture wider or
/// higher than 4096 pixels.
[[nodiscard]] api::ImageRgb8 octomap_picture(const TableMap& map, int px_per_voxel = 2);

}  // namespace pbd::perception
