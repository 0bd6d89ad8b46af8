#pragma once

// Private: views of api::Image as cv::Mat (no copy) and copies back.

#include <opencv2/core.hpp>
#include <string>

#include "pbd/api/image.hpp"
#include "pbd/perception/error/error.hpp"

namespace pbd::perception::detail {

template <class T>
int cv_depth();
template <>
inline int cv_depth<std::uint8_t>() {
  return CV_8U;
}
template <>
inline int cv_depth<float>() {
  return CV_32F;
}
template <>
inline int cv_depth<std::uint16_t>() {
  return CV_16U;
}

/// A cv::Mat header over the image's pixels (shares the data).
template <class T>
cv::Mat view(const api::Image<T>& im) {
  return cv::Mat(im.height, im.width, CV_MAKETYPE(cv_depth<T>(), im.channels),
                 const_cast<T*>(im.data.data()));
}

/// Copies a continuous or non-continuous cv::Mat into an api::Image.
template <class T>
void copy_to(const cv::Mat& m, api::Image<T>& out) {
  out.width = m.cols;
  out.height = m.rows;
  out.channels = m.channels();
  out.data.resize(static_cast<std::size_t>(m.cols) * static_cast<std::size_t>(m.rows) *
                  static_cast<std::size_t>(m.channels()));
  cv::Mat dst(m.rows, m.cols, m.type(), out.data.data());
  m.copyTo(dst);
}

/// Throws kImageType unless `im` is a non-empty 1- or 3-channel image.
template <class T>
void check_image(const api::Image<T>& im, const std::string& field) {
  if (im.empty() || im.data.size() != im.pixels() * static_cast<std::size_t>(im.channels)) {
    throw PerceptionError(ErrorCode::kImageType, field,
                          std::to_string(im.width) + "x" + std::to_string(im.height),
                          "empty image, or pixel data of the wrong size");
  }
  if (im.channels != 1 && im.channels != 3) {
    throw PerceptionError(ErrorCode::kImageType, field + ".channels", std::to_string(im.channels),
                          "must be 1 (grey) or 3 (RGB)");
  }
}

/// Throws kImageSize unless a and b have the same size, kImageType unless the same channels.
template <class T>
void check_pair(const api::Image<T>& a, const api::Image<T>& b, const std::string& fa,
                const std::string& fb) {
  check_image(a, fa);
  check_image(b, fb);
  if (a.width != b.width || a.height != b.height) {
    throw PerceptionError(
        ErrorCode::kImageSize, fb, std::to_string(b.width) + "x" + std::to_string(b.height),
        "differs from " + fa + " " + std::to_string(a.width) + "x" + std::to_string(a.height));
  }
  if (a.channels != b.channels) {
    throw PerceptionError(ErrorCode::kImageType, fb + ".channels", std::to_string(b.channels),
                          "differs from " + fa + ".channels " + std::to_string(a.channels));
  }
}

}  // namespace pbd::perception::detail
