#include "pbd/perception/objects/motion.hpp"

#include <cstdlib>
#include <string>

#include "pbd/perception/error/error.hpp"

namespace pbd::perception {
namespace {

void check_like(const api::ImageRgb8& ref, const api::Image<std::uint8_t>& im, int channels,
                const char* field) {
  if (im.empty() || im.channels != channels ||
      im.data.size() != im.pixels() * static_cast<std::size_t>(channels)) {
    throw PerceptionError(ErrorCode::kImageType, field, std::to_string(im.channels) + " channels",
                          "need a non-empty image of " + std::to_string(channels) + " channel(s)");
  }
  if (!ref.empty() && (im.width != ref.width || im.height != ref.height)) {
    throw PerceptionError(ErrorCode::kImageSize, field,
                          std::to_string(im.width) + "x" + std::to_string(im.height),
                          "differs from the background's " + std::to_string(ref.width) + "x" +
                              std::to_string(ref.height));
  }
}

// out = 255 where a and b differ by more than t in a channel; returns the count.
std::size_t difference(const api::ImageRgb8& a, const api::ImageRgb8& b, int t,
                       api::ImageGray8& out) {
  if (out.width != a.width || out.height != a.height || out.data.size() != a.pixels())
    out = api::ImageGray8(a.width, a.height, 1);
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.pixels(); ++i) {
    const std::uint8_t* p = &a.data[3 * i];
    const std::uint8_t* q = &b.data[3 * i];
    const bool changed =
        std::abs(p[0] - q[0]) > t || std::abs(p[1] - q[1]) > t || std::abs(p[2] - q[2]) > t;
    out.data[i] = changed ? 255 : 0;
    n += changed ? 1 : 0;
  }
  return n;
}

}  // namespace

MotionDetector::MotionDetector(MotionOptions options) : options_(options) {
  if (options_.change_threshold < 0 || options_.change_threshold > 254) {
    throw PerceptionError(ErrorCode::kBadOption, "change_threshold",
                          std::to_string(options_.change_threshold), "must be 0-254");
  }
  if (options_.min_pixels < 1)
    throw PerceptionError(ErrorCode::kBadOption, "min_pixels", std::to_string(options_.min_pixels),
                          "must be >= 1");
  if (options_.quiet_frames < 1)
    throw PerceptionError(ErrorCode::kBadOption, "quiet_frames",
                          std::to_string(options_.quiet_frames), "must be >= 1");
  if (!(options_.moved_fraction > 0 && options_.moved_fraction <= 1)) {
    throw PerceptionError(ErrorCode::kBadOption, "moved_fraction",
                          std::to_string(options_.moved_fraction), "must be in (0, 1]");
  }
}

void MotionDetector::set_background(const api::ImageRgb8& background,
                                    std::vector<api::ImageGray8> object_masks) {
  check_like(api::ImageRgb8(), background, 3, "background");
  mask_pixels_.clear();
  for (const auto& m : object_masks) {
    check_like(background, m, 1, "object_masks");
    std::size_t n = 0;
    for (auto v : m.data) n += v ? 1 : 0;
    mask_pixels_.push_back(n);
  }
  background_ = background;
  previous_ = background;
  masks_ = std::move(object_masks);
  background_change_ = api::ImageGray8();
  frame_change_ = api::ImageGray8();
  moving_pixels_ = 0;
  frame_ = -1;
  in_movement_ = false;
  quiet_ = 0;
  share_at_start_.assign(masks_.size(), 0.0);
  events_.clear();
}

double MotionDetector::changed_share(std::size_t object) const {
  if (mask_pixels_[object] == 0 || background_change_.empty()) return 0;
  std::size_t n = 0;
  const auto& m = masks_[object].data;
  for (std::size_t i = 0; i < m.size(); ++i) n += m[i] && background_change_.data[i] ? 1 : 0;
  return static_cast<double>(n) / static_cast<double>(mask_pixels_[object]);
}

void MotionDetector::add_frame(const api::ImageRgb8& frame) {
  if (background_.empty())
    throw PerceptionError(ErrorCode::kBadOption, "background", "(none)",
                          "call set_background() first");
  check_like(background_, frame, 3, "frame");
  ++frame_;
  moving_pixels_ = difference(frame, previous_, options_.change_threshold, frame_change_);
  (void)difference(frame, background_, options_.change_threshold, background_change_);
  previous_.data = frame.data;  // same size: no allocation
  const bool moving_now = moving_pixels_ >= static_cast<std::size_t>(options_.min_pixels);
  if (!in_movement_) {
    if (!moving_now) return;
    in_movement_ = true;
    start_ = last_moving_ = frame_;
    quiet_ = 0;  // (share_at_start_: the shares when the last movement ended, 0 at first)
    return;
  }
  if (moving_now) {
    last_moving_ = frame_;
    quiet_ = 0;
    return;
  }
  if (++quiet_ < options_.quiet_frames) return;
  in_movement_ = false;
  for (std::size_t k = 0; k < masks_.size(); ++k) {
    const double share = changed_share(k);
    if (share - share_at_start_[k] >= options_.moved_fraction)
      events_.push_back({k, start_, last_moving_});
    share_at_start_[k] = share;
  }
}

}  // namespace pbd::perception
