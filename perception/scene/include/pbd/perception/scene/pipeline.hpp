#pragma once

// One stereo frame through the geometric half of the perception service:
// rectified pair -> depth -> organised cloud -> table and object regions ->
// octomap update. Bad frames (images of the wrong size or type, no valid
// disparity, an empty cloud, no table) come back as a typed FrameError and
// are counted by kind; the pipeline keeps its map and goes on with the next
// frame, which is what the service needs to log, count and keep serving.

#include <array>
#include <cstdint>
#include <string>

#include "pbd/api/camera.hpp"
#include "pbd/api/image.hpp"
#include "pbd/api/result.hpp"
#include "pbd/perception/error/error.hpp"
#include "pbd/perception/scene/cloud.hpp"
#include "pbd/perception/scene/table.hpp"
#include "pbd/perception/scene/table_map.hpp"
#include "pbd/perception/stereo/depth.hpp"

namespace pbd::perception {

/// Settings of each stage.
struct PipelineOptions {
  DepthOptions depth;
  TableOptions table;
  TableMapOptions map;
  bool update_map = true;  ///< false: depth and segmentation only
};

/// What one good frame gave.
struct FrameResult {
  DepthFrame depth;
  PointCloud cloud;  ///< organised, table frame
  TableScene scene;  ///< table plane and object regions
};

/// Why a frame was dropped.
struct FrameError {
  ErrorCode code = ErrorCode::kIo;
  std::string field;    ///< the offending field
  std::string message;  ///< one line naming the problem and the value
};

/// Runs frames of one rectified rig. Not thread-safe (one per stream).
class StereoPipeline {
 public:
  /// Throws PerceptionError for a rig that is not rectified or bad options
  /// (configuration errors are not frame errors).
  StereoPipeline(const api::StereoRig& rig, const PipelineOptions& options = {});

  /// Processes one rectified pair; on a bad frame returns its error and
  /// counts it; the map is left as it was.
  [[nodiscard]] api::Result<FrameResult, FrameError> process(const api::Image<std::uint8_t>& left,
                                                             const api::Image<std::uint8_t>& right);

  [[nodiscard]] const TableMap& map() const noexcept { return map_; }
  [[nodiscard]] TableMap& map() noexcept { return map_; }
  /// Frames processed without error.
  [[nodiscard]] std::uint64_t frames_ok() const noexcept { return ok_; }
  /// Frames dropped, by ErrorCode.
  [[nodiscard]] const std::array<std::uint64_t, kErrorCodeCount>& errors() const noexcept {
    return errors_;
  }
  /// Frames dropped in all.
  [[nodiscard]] std::uint64_t frames_failed() const noexcept;

 private:
  api::StereoRig rig_;
  PipelineOptions options_;
  StereoDepth depth_;
  TableSegmenter segmenter_;
  TableMap map_;
  std::uint64_t ok_ = 0;
  std::array<std::uint64_t, kErrorCodeCount> errors_{};
};

}  // namespace pbd::perception
