#include "frame_ring.hpp"

#include <algorithm>
#include <cstring>
#include <string>

#include "pbd/api/error.hpp"

namespace pbd::perception_service {

FrameRing::FrameRing(int width, int height, std::size_t slots)
    : width_(width), height_(height), frame_bytes_(0) {
  if (width <= 0 || height <= 0) {
    throw api::InputError("calibration.left", std::to_string(width) + "x" + std::to_string(height),
                          "frame size must be positive");
  }
  if (slots == 0) throw api::InputError("slots", "0", "a ring needs at least one slot");
  frame_bytes_ = static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3;
  slots_.resize(slots);
  for (auto& s : slots_) {
    s.left.resize(frame_bytes_);
    s.right.resize(frame_bytes_);
  }
}

void FrameRing::push(double stamp_s, std::uint64_t seq, const std::uint8_t* left,
                     const std::uint8_t* right) {
  Slot& s = slots_[next_];
  if (s.used) ++evicted_;
  s.used = true;
  s.stamp = stamp_s;
  s.seq = seq;
  std::memcpy(s.left.data(), left, frame_bytes_);
  std::memcpy(s.right.data(), right, frame_bytes_);
  next_ = (next_ + 1) % slots_.size();
  ++pushed_;
  newest_stamp_ = pushed_ == 1 ? stamp_s : std::max(newest_stamp_, stamp_s);
}

FrameRing::Lookup FrameRing::find(double t, std::size_t& index) const {
  bool any = false, found = false;
  double best = 0;
  std::size_t newest_i = 0;
  double newest_s = 0;
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    const Slot& s = slots_[i];
    if (!s.used) continue;
    if (!any || s.stamp > newest_s) newest_s = s.stamp, newest_i = i;
    any = true;
    if (s.stamp <= t && (!found || s.stamp > best)) best = s.stamp, index = i, found = true;
  }
  if (!any) return evicted_ > 0 ? Lookup::kEvicted : Lookup::kNone;
  if (found && newest_s > t) return Lookup::kFound;
  if (found) {  // every frame is at or before t: a later one may still come
    index = newest_i;
    return newest_s == t ? Lookup::kFound : Lookup::kNotYet;
  }
  return evicted_ > 0 ? Lookup::kEvicted : Lookup::kNone;
}

void FrameRing::copy(std::size_t index, api::ImageRgb8& left, api::ImageRgb8& right) const {
  for (api::ImageRgb8* im : {&left, &right}) {
    im->width = width_, im->height = height_, im->channels = 3;
    im->data.resize(frame_bytes_);
  }
  std::memcpy(left.data.data(), slots_[index].left.data(), frame_bytes_);
  std::memcpy(right.data.data(), slots_[index].right.data(), frame_bytes_);
}

bool FrameRing::newest(std::size_t& index) const {
  bool any = false;
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    if (slots_[i].used && (!any || slots_[i].stamp > slots_[index].stamp)) index = i, any = true;
  }
  return any;
}

std::size_t FrameRing::size() const noexcept {
  return static_cast<std::size_t>(
      std::count_if(slots_.begin(), slots_.end(), [](const Slot& s) { return s.used; }));
}

}  // namespace pbd::perception_service
