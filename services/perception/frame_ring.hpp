#pragma once

// The ring buffer of one session's stereo frames, keyed by device time:
// preallocated slots of the calibrated size (no allocation per frame), the
// oldest overwritten when full, frames older than the length dropped. Plain
// C++; the service guards it with its own mutex.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "pbd/api/image.hpp"

namespace pbd::perception_service {

/// Recent frames of one session.
class FrameRing {
 public:
  /// `slots` frames of `width` x `height` RGB pairs, covering at most
  /// `length_s` of device time. Throws api::InputError for a non-positive
  /// size, no slot or a non-positive length.
  FrameRing(int width, int height, std::size_t slots, double length_s);

  /// Copies a frame in (`left`, `right`: width * height * 3 bytes each, RGB
  /// row-major), taken at device time `stamp_s`. Overwrites the oldest frame
  /// when full; forgets frames more than length_s older than the newest.
  void push(double stamp_s, std::uint64_t seq, const std::uint8_t* left, const std::uint8_t* right);

  /// Answer of find().
  enum class Lookup {
    kFound = 0,    ///< `index` is the newest frame at or before the time
    kNotYet = 1,   ///< every frame is older than the time: the one just before may still come
    kEvicted = 2,  ///< every frame kept is newer, and older ones were dropped
    kNone = 3,     ///< no frame at or before the time was ever taken
  };
  /// The newest frame with stamp <= `t_s`; `index` is set for kFound, and
  /// for kNotYet to the newest frame (the caller may settle for it).
  [[nodiscard]] Lookup find(double t_s, std::size_t& index) const;
  /// Copies frame `index` out into `left`, `right` (resized once, then reused).
  void copy(std::size_t index, api::ImageRgb8& left, api::ImageRgb8& right) const;
  /// Device time and sequence number of frame `index`.
  [[nodiscard]] double stamp(std::size_t index) const { return slots_[index].stamp; }
  [[nodiscard]] std::uint64_t seq(std::size_t index) const { return slots_[index].seq; }
  /// Newest frame, if any (false when empty).
  [[nodiscard]] bool newest(std::size_t& index) const;

  [[nodiscard]] int width() const noexcept { return width_; }
  [[nodiscard]] int height() const noexcept { return height_; }
  /// Frames held now.
  [[nodiscard]] std::size_t size() const noexcept;
  /// Slots preallocated.
  [[nodiscard]] std::size_t capacity() const noexcept { return slots_.size(); }
  /// Bytes of image memory preallocated (both images of every slot).
  [[nodiscard]] std::size_t bytes() const noexcept { return slots_.size() * 2 * frame_bytes_; }
  /// Frames dropped to make room or for age.
  [[nodiscard]] std::uint64_t evicted() const noexcept { return evicted_; }
  /// Frames pushed.
  [[nodiscard]] std::uint64_t pushed() const noexcept { return pushed_; }

 private:
  struct Slot {
    bool used = false;
    double stamp = 0;
    std::uint64_t seq = 0;
    std::vector<std::uint8_t> left, right;
  };
  int width_, height_;
  std::size_t frame_bytes_;
  double length_s_;
  std::vector<Slot> slots_;
  std::size_t next_ = 0;
  std::uint64_t evicted_ = 0, pushed_ = 0;
  double newest_stamp_ = 0;
};

}  // namespace pbd::perception_service
