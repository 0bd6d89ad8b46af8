#pragma once

// The current scene from a stream of stereo frames: the table's octomap
// (table_map.hpp: rays from the sensor origin clear free space; an object
// that moved is cleared from where it was) and the objects on the table
// (table regions, recognised against the object library, placed by 3D
// template matching of their label; a fit the depth image does not bear
// out, fit_doubt(), keeps the region's box instead) as an
// api::SceneDescription that refers to the octomap saved as a .bt file.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pbd/api/camera.hpp"
#include "pbd/api/image.hpp"
#include "pbd/api/objects.hpp"
#include "pbd/api/result.hpp"
#include "pbd/api/scene.hpp"
#include "pbd/perception/attention/attention.hpp"
#include "pbd/perception/scene/pipeline.hpp"
#include "pbd/perception/scene/table_map.hpp"

namespace pbd::perception {

/// Settings of the scene tracker.
struct SceneTrackerOptions {
  DepthOptions depth;
  TableOptions table;
  TableMapOptions map;
  TemplateMatchOptions templates;
  int max_template_points = 400;  ///< region points template matching uses, >= 10
  /// A tracked object counts as moved (its old box is cleared from the map)
  /// when no region of the new frame lies within this of its old position, m.
  double moved_m = 0.04;
  /// Regions smaller than this many points are not reported as objects.
  int min_object_points = 80;
};

/// Keeps the octomap and the current objects of one rig. Not thread-safe.
class SceneTracker {
 public:
  /// Throws as AttentionAnalyser's constructor and TableMap's.
  SceneTracker(const api::StereoRig& rig, const api::ObjectCatalog& catalog, ObjectLibrary library,
               const SceneTrackerOptions& options = {});
  ~SceneTracker();
  SceneTracker(SceneTracker&&) noexcept;
  SceneTracker& operator=(SceneTracker&&) noexcept;
  SceneTracker(const SceneTracker&) = delete;
  SceneTracker& operator=(const SceneTracker&) = delete;

  /// Integrates the rectified pair taken at device time `stamp_s` (s): the
  /// map is updated from its cloud (objects that left their place cleared
  /// first) and the scene's objects replaced by this frame's, recognised.
  /// Returns the new scene (revision + 1, stamp_s, octomap_path as last set
  /// by save_map(), else empty); a bad frame returns its FrameError, counts
  /// it, and leaves map and scene as they were.
  [[nodiscard]] api::Result<api::SceneDescription, FrameError> update(const api::ImageRgb8& left,
                                                                      const api::ImageRgb8& right,
                                                                      double stamp_s);
  /// Saves the octomap as `path` (.bt or .ot, written to a temporary file
  /// and renamed, so a reader never sees half a file) and makes the scene
  /// refer to it. Throws PerceptionError as TableMap::save().
  void save_map(const std::string& path);

  /// The current scene (empty before the first good frame).
  [[nodiscard]] const api::SceneDescription& scene() const noexcept;
  [[nodiscard]] const TableMap& map() const noexcept;
  /// Frames integrated.
  [[nodiscard]] std::uint64_t frames_ok() const noexcept;
  /// Frames dropped.
  [[nodiscard]] std::uint64_t frames_failed() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::perception
