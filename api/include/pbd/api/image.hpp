#pragma once

// Plain image containers shared by the simulators and perception, so that
// neither needs OpenCV in a public header. Row-major, channels interleaved:
// channel c of pixel (u, v) is data[(v * width + u) * channels + c]; u is the
// column (0 at the left), v the row (0 at the top), as in OpenCV.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace pbd::api {

/// An image of `channels` interleaved values of type T per pixel.
template <class T>
struct Image {
  int width = 0;        ///< columns, pixels
  int height = 0;       ///< rows, pixels
  int channels = 1;     ///< values per pixel (3 for RGB)
  std::vector<T> data;  ///< width * height * channels values, row-major

  Image() = default;
  /// A `width` x `height` image with `channels` values per pixel, all `fill`.
  Image(int w, int h, int c = 1, T fill = T{})
      : width(w),
        height(h),
        channels(c),
        data(
            static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * static_cast<std::size_t>(c),
            fill) {}

  /// True when the image has no pixels.
  [[nodiscard]] bool empty() const noexcept { return width <= 0 || height <= 0; }
  /// width * height.
  [[nodiscard]] std::size_t pixels() const noexcept {
    return static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  }
  /// First value of row v.
  [[nodiscard]] T* row(int v) noexcept {
    return data.data() + static_cast<std::size_t>(v) * static_cast<std::size_t>(width) *
                             static_cast<std::size_t>(channels);
  }
  [[nodiscard]] const T* row(int v) const noexcept {
    return data.data() + static_cast<std::size_t>(v) * static_cast<std::size_t>(width) *
                             static_cast<std::size_t>(channels);
  }
  /// Channel c of pixel (u, v); no bounds check.
  [[nodiscard]] T& at(int u, int v, int c = 0) noexcept {
    return row(v)[static_cast<std::size_t>(u) * static_cast<std::size_t>(channels) +
                  static_cast<std::size_t>(c)];
  }
  [[nodiscard]] const T& at(int u, int v, int c = 0) const noexcept {
    return row(v)[static_cast<std::size_t>(u) * static_cast<std::size_t>(channels) +
                  static_cast<std::size_t>(c)];
  }
};

/// 8-bit colour image, channels = 3 in R, G, B order (OpenCV code converts to BGR).
using ImageRgb8 = Image<std::uint8_t>;
/// 8-bit single-channel image (grey levels, masks with 0/255).
using ImageGray8 = Image<std::uint8_t>;
/// Depth along the camera's optical axis (z), metres; NaN where there is no measurement.
using DepthImage = Image<float>;
/// Disparity, pixels (left x minus right x of the same point); NaN where invalid.
using DisparityImage = Image<float>;
/// Per-pixel integer labels (object ids).
using LabelImage = Image<std::uint16_t>;

}  // namespace pbd::api
