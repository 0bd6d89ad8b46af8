#include "pbd/perception/objects/pictures.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "pbd/perception/error/error.hpp"

namespace pbd::perception {
namespace {

void put(api::ImageRgb8& im, int u, int v, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  if (u < 0 || v < 0 || u >= im.width || v >= im.height) return;
  im.at(u, v, 0) = r, im.at(u, v, 1) = g, im.at(u, v, 2) = b;
}

std::uint8_t byte(double x) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(x, 0.0, 1.0) * 255));
}

}  // namespace

api::ImageRgb8 vote_matrix_picture(const VoteMatrix& votes, int width, int height,
                                   const Eigen::Vector2d* mark) {
  if (votes.votes.empty() || votes.cols <= 0 || votes.rows <= 0)
    throw PerceptionError(ErrorCode::kBadOption, "votes", "empty", "no cell to draw");
  if (width < 1 || height < 1) {
    throw PerceptionError(ErrorCode::kBadOption, "width",
                          std::to_string(width) + "x" + std::to_string(height), "must be positive");
  }
  const auto [lo_it, hi_it] = std::minmax_element(votes.votes.begin(), votes.votes.end());
  const double lo = *lo_it, span = std::max(1e-12, *hi_it - lo);
  api::ImageRgb8 im(width, height, 3);
  const double cx = (votes.scan.window_width - 1) / 2.0, cy = (votes.scan.window_height - 1) / 2.0;
  for (int v = 0; v < height; ++v) {
    const int r =
        std::clamp(static_cast<int>(std::lround((v - cy) / votes.scan.step)), 0, votes.rows - 1);
    for (int u = 0; u < width; ++u) {
      const int c =
          std::clamp(static_cast<int>(std::lround((u - cx) / votes.scan.step)), 0, votes.cols - 1);
      const double x = (votes.at(c, r) - lo) / span;  // 0..1: black, red, yellow, white
      put(im, u, v, byte(3 * x), byte(3 * x - 1), byte(3 * x - 2));
    }
  }
  if (mark) {
    const int mu = static_cast<int>(std::lround(mark->x())),
              mv = static_cast<int>(std::lround(mark->y()));
    for (int d = -4; d <= 4; ++d) put(im, mu + d, mv, 0, 255, 0), put(im, mu, mv + d, 0, 255, 0);
  }
  return im;
}

api::ImageRgb8 mask_picture(const api::ImageRgb8& image, const api::ImageGray8& mask) {
  if (image.empty() || image.channels != 3 || mask.channels != 1) {
    throw PerceptionError(
        ErrorCode::kImageType, "image",
        std::to_string(image.channels) + " / " + std::to_string(mask.channels) + " channels",
        "need an RGB image and a 1-channel mask");
  }
  if (mask.width != image.width || mask.height != image.height) {
    throw PerceptionError(ErrorCode::kImageSize, "mask",
                          std::to_string(mask.width) + "x" + std::to_string(mask.height),
                          "differs from the image");
  }
  api::ImageRgb8 im = image;
  for (std::size_t i = 0; i < image.pixels(); ++i) {
    std::uint8_t* p = &im.data[3 * i];
    if (mask.data[i]) {
      p[0] = static_cast<std::uint8_t>((p[0] + 255) / 2),
      p[1] = static_cast<std::uint8_t>(p[1] / 2),
      p[2] = static_cast<std::uint8_t>((p[2] + 255) / 2);
    } else {
      for (int c = 0; c < 3; ++c) p[c] = static_cast<std::uint8_t>(p[c] / 3);
    }
  }
  return im;
}

api::ImageRgb8 hue_histogram_picture(const std::array<double, api::kHueBins>& h, int bar_width,
                                     int height) {
  if (bar_width < 1 || height < 1) {
    throw PerceptionError(ErrorCode::kBadOption, "bar_width",
                          std::to_string(bar_width) + ", " + std::to_string(height),
                          "must be positive");
  }
  api::ImageRgb8 im(bar_width * api::kHueBins, height, 3, 255);
  const double peak = std::max(1e-12, *std::max_element(h.begin(), h.end()));
  for (int b = 0; b < api::kHueBins; ++b) {
    // The bin's centre hue at full saturation and value.
    const double hue = (b + 0.5) * 30.0 / 60.0;  // sextant 0..6
    const double x = 1 - std::abs(std::fmod(hue, 2.0) - 1);
    const int s = static_cast<int>(hue);
    const std::array<double, 3> rgb = s == 0   ? std::array<double, 3>{1, x, 0}
                                      : s == 1 ? std::array<double, 3>{x, 1, 0}
                                      : s == 2 ? std::array<double, 3>{0, 1, x}
                                      : s == 3 ? std::array<double, 3>{0, x, 1}
                                      : s == 4 ? std::array<double, 3>{x, 0, 1}
                                               : std::array<double, 3>{1, 0, x};
    const int bar = static_cast<int>(std::lround(h[static_cast<std::size_t>(b)] / peak * height));
    for (int v = height - bar; v < height; ++v) {
      for (int u = b * bar_width + 1; u < (b + 1) * bar_width - 1; ++u)
        put(im, u, v, byte(rgb[0]), byte(rgb[1]), byte(rgb[2]));
    }
  }
  return im;
}

api::ImageRgb8 cch_picture(const api::ColourCooccurrence& cch, int cell) {
  const std::size_t n = cch.palette.size();
  if (n == 0 || cch.counts.size() != n * n || cell < 1) {
    throw PerceptionError(
        ErrorCode::kBadOption, "cch",
        std::to_string(n) + " colours, " + std::to_string(cch.counts.size()) + " counts",
        "need palette^2 counts and cell >= 1");
  }
  const int side = static_cast<int>(n + 1) * cell;
  api::ImageRgb8 im(side, side, 3, 255);
  const double peak = std::max(1e-12, *std::max_element(cch.counts.begin(), cch.counts.end()));
  auto square = [&](int i, int j, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    for (int v = i * cell; v < (i + 1) * cell; ++v) {
      for (int u = j * cell; u < (j + 1) * cell; ++u) put(im, u, v, r, g, b);
    }
  };
  for (std::size_t k = 0; k < n; ++k) {
    const auto& c = cch.palette[k];
    square(0, static_cast<int>(k) + 1, byte(c.x()), byte(c.y()), byte(c.z()));
    square(static_cast<int>(k) + 1, 0, byte(c.x()), byte(c.y()), byte(c.z()));
    for (std::size_t j = 0; j < n; ++j) {
      const std::uint8_t g = byte(cch.counts[k * n + j] / peak);
      square(static_cast<int>(k) + 1, static_cast<int>(j) + 1, g, g, g);
    }
  }
  return im;
}

api::ImageRgb8 octomap_picture(const TableMap& map, int px_per_voxel) {
  if (px_per_voxel < 1)
    throw PerceptionError(ErrorCode::kBadOption, "px_per_voxel", std::to_string(px_per_voxel),
                          "must be at least 1");
  const auto voxels = map.occupied_voxels();
  if (voxels.empty()) return api::ImageRgb8(1, 1, 3, 128);
  Eigen::Vector3i lo = voxels.front(), hi = voxels.front();
  for (const auto& v : voxels) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  lo -= Eigen::Vector3i::Ones(), hi += Eigen::Vector3i::Ones();
  const Eigen::Vector3i n = hi - lo + Eigen::Vector3i::Ones();
  const int gap = 4 * px_per_voxel;
  const long width = static_cast<long>(n.x()) * px_per_voxel;
  const long height = static_cast<long>(n.y() + n.z()) * px_per_voxel + gap;
  if (width > 4096 || height > 4096) {
    throw PerceptionError(ErrorCode::kBadOption, "px_per_voxel", std::to_string(px_per_voxel),
                          "the picture would be " + std::to_string(width) + "x" +
                              std::to_string(height) + " pixels (at most 4096)");
  }
  api::ImageRgb8 im(static_cast<int>(width), static_cast<int>(height), 3, 255);
  const int top_h = n.y() * px_per_voxel;
  const int front_y0 = top_h + gap;
  // Grid lines every 10 cm (table frame) in both views.
  const double res = map.resolution();
  const auto grid = [&](int voxel, int lo_voxel) {
    const double a = voxel * res, b = (voxel + 1) * res;
    return std::floor(a / 0.1) != std::floor(b / 0.1) || voxel == lo_voxel;
  };
  for (int i = 0; i < n.x(); ++i) {
    if (!grid(lo.x() + i, lo.x())) continue;
    for (int v = 0; v < im.height; ++v) put(im, (i + 1) * px_per_voxel - 1, v, 215, 215, 215);
  }
  for (int j = 0; j < n.y(); ++j) {
    if (!grid(lo.y() + j, lo.y())) continue;
    for (int u = 0; u < im.width; ++u) put(im, u, top_h - (j + 1) * px_per_voxel, 215, 215, 215);
  }
  for (int k = 0; k < n.z(); ++k) {
    if (!grid(lo.z() + k, lo.z())) continue;
    for (int u = 0; u < im.width; ++u)
      put(im, u, front_y0 + (n.z() - 1 - k) * px_per_voxel, 215, 215, 215);
  }
  // Highest voxel per column (top view) and per (x, z) cell (front view).
  std::vector<int> top(static_cast<std::size_t>(n.x()) * n.y(), -1);
  std::vector<std::uint8_t> front(static_cast<std::size_t>(n.x()) * n.z(), 0);
  for (const auto& v : voxels) {
    const Eigen::Vector3i r = v - lo;
    int& t = top[static_cast<std::size_t>(r.y()) * n.x() + r.x()];
    t = std::max(t, r.z());
    front[static_cast<std::size_t>(r.z()) * n.x() + r.x()] = 1;
  }
  const auto fill = [&](int u0, int v0, double h) {
    // Dark blue (low) to yellow (high).
    const std::uint8_t r = byte(h), g = byte(0.15 + 0.75 * h), b = byte(0.55 * (1 - h));
    for (int dv = 0; dv < px_per_voxel; ++dv) {
      for (int du = 0; du < px_per_voxel; ++du) put(im, u0 + du, v0 + dv, r, g, b);
    }
  };
  const double z_span = std::max(1, n.z() - 1);
  for (int j = 0; j < n.y(); ++j) {
    for (int i = 0; i < n.x(); ++i) {
      const int t = top[static_cast<std::size_t>(j) * n.x() + i];
      if (t >= 0) fill(i * px_per_voxel, top_h - (j + 1) * px_per_voxel, t / z_span);
    }
  }
  for (int k = 0; k < n.z(); ++k) {
    for (int i = 0; i < n.x(); ++i) {
      if (front[static_cast<std::size_t>(k) * n.x() + i])
        fill(i * px_per_voxel, front_y0 + (n.z() - 1 - k) * px_per_voxel, k / z_span);
    }
  }
  return im;
}

}  // namespace pbd::perception
