#pragma once

// The object library pbd-perception labels against, trained at startup from
// seeded renders of the catalogue's objects (sim's stereo renderer; the
// same recipe as pbd-eval objects): `scenes` table scenes without a hand,
// seeds first_seed.., every object view of at least 300 pixels, its
// true-label mask for the colour histograms and, for the shape histogram,
// 3D template matching of the stereo depth under that mask (the analysis's
// depth, table and template settings). Training scenes use seeds 5000-5039
// by default; tests and evaluations hold out other seeds (9000 on). Takes a
// few seconds at 280x200 on this machine (measured by the tests' log line).

#include <cstdint>
#include <string>
#include <vector>

#include "pbd/api/camera.hpp"
#include "pbd/api/objects.hpp"
#include "pbd/perception/attention/attention.hpp"

namespace pbd::perception_service {

/// How the library is rendered.
struct RenderedLibraryOptions {
  int scenes = 40;                  ///< training scenes
  std::uint64_t first_seed = 5000;  ///< their seeds: first_seed + i
  int min_pixels = 300;             ///< least visible pixels of a training view
  perception::ObjectLibraryOptions library;
  /// Depth, table and template-matching settings of the shape histograms:
  /// those of the analysis that will use the library.
  perception::AttentionOptions attention;
  /// Views per label that get a shape histogram (the first in seed order;
  /// the label's stored shape histogram is their mean): 3D template
  /// matching against every template costs tens of ms per view, and a
  /// session with a new rig waits for its library at its first attention
  /// point. 0: colour only.
  int shape_views_per_label = 8;
};

/// Renders training scenes seen by `rig` and trains the library on them,
/// leaving out the labels in `exclude`. Throws what the renderer and
/// train_object_library() throw.
[[nodiscard]] perception::ObjectLibrary render_object_library(
    const api::StereoRig& rig, const api::ObjectCatalog& catalog,
    const RenderedLibraryOptions& options = {}, const std::vector<std::string>& exclude = {});

}  // namespace pbd::perception_service
