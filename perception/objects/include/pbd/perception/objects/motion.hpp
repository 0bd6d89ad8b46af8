#pragma once

// Motion detection by background subtraction (Ekvall & Kragic §V.A): a
// background image per subtask, a per-pixel change threshold, the moving
// pixels of each frame, and the start and end of each object's movement
// (the action boundaries of §V). Plain C++, images as api::Image.

#include <cstddef>
#include <vector>

#include "pbd/api/image.hpp"

namespace pbd::perception {

/// Thresholds of motion detection.
struct MotionOptions {
  int change_threshold = 25;  ///< a pixel changed when one of its R, G, B differs by more than
                              ///< this, grey levels (0-254)
  int min_pixels = 40;   ///< a frame is moving when at least this many pixels changed since the
                         ///< previous frame (>= 1)
  int quiet_frames = 3;  ///< a movement ends after this many frames without motion (>= 1)
  /// An object moved in a movement when the share of its background region
  /// that differs from the background grew by at least this, (0, 1].
  double moved_fraction = 0.5;
};

/// One object's movement.
struct MovementEvent {
  std::size_t object = 0;  ///< index into set_background()'s object masks
  int start_frame =
      0;  ///< first moving frame of the movement (frames counted from 0 after set_background)
  int end_frame = 0;  ///< last moving frame of the movement
};

/// Watches a stream of frames of one subtask for moving objects. Keeps its
/// buffers (no allocation per frame once sized); not for two threads at once.
class MotionDetector {
 public:
  /// Throws PerceptionError kBadOption for options out of their ranges.
  explicit MotionDetector(MotionOptions options = {});

  /// Starts a subtask: `background` (RGB) is the scene before it, and
  /// `object_masks` (1 channel, same size, non-zero = object) the regions of
  /// the objects in it. Clears frames and events. Throws PerceptionError
  /// kImageType / kImageSize.
  void set_background(const api::ImageRgb8& background, std::vector<api::ImageGray8> object_masks);
  /// Adds the next frame (RGB, the background's size). Throws PerceptionError
  /// kImageType / kImageSize, kBadOption before set_background().
  void add_frame(const api::ImageRgb8& frame);

  /// Pixels of the last frame that differ from the background (255), or an empty image before the
  /// first frame.
  [[nodiscard]] const api::ImageGray8& background_change() const noexcept {
    return background_change_;
  }
  /// Pixels of the last frame that differ from the frame before (255).
  [[nodiscard]] const api::ImageGray8& frame_change() const noexcept { return frame_change_; }
  /// Changed pixels of the last frame against the previous one.
  [[nodiscard]] std::size_t moving_pixels() const noexcept { return moving_pixels_; }
  /// Whether a movement is under way (started and not yet quiet for quiet_frames).
  [[nodiscard]] bool moving() const noexcept { return in_movement_; }
  /// Movements that have ended, in order.
  [[nodiscard]] const std::vector<MovementEvent>& events() const noexcept { return events_; }

 private:
  [[nodiscard]] double changed_share(std::size_t object) const;

  MotionOptions options_;
  api::ImageRgb8 background_, previous_;
  std::vector<api::ImageGray8> masks_;
  std::vector<std::size_t> mask_pixels_;
  api::ImageGray8 background_change_, frame_change_;
  std::size_t moving_pixels_ = 0;
  int frame_ = -1;
  bool in_movement_ = false;
  int start_ = 0, last_moving_ = 0, quiet_ = 0;
  std::vector<double> share_at_start_;
  std::vector<MovementEvent> events_;
};

}  // namespace pbd::perception
