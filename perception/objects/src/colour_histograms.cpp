#include "pbd/perception/objects/colour_histograms.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "pbd/perception/error/error.hpp"

namespace pbd::perception {
namespace {

void check_rgb(const api::ImageRgb8& image, const char* field) {
  if (image.empty() || image.channels != 3 || image.data.size() != image.pixels() * 3) {
    throw PerceptionError(ErrorCode::kImageType, field,
                          std::to_string(image.channels) + " channels",
                          "need a non-empty RGB image (3 channels)");
  }
}

void check_mask(const api::ImageRgb8& image, const api::ImageGray8& mask) {
  if (mask.empty() || mask.channels != 1 || mask.data.size() != mask.pixels()) {
    throw PerceptionError(ErrorCode::kImageType, "mask",
                          std::to_string(mask.channels) + " channels",
                          "need a non-empty 1-channel mask");
  }
  if (mask.width != image.width || mask.height != image.height) {
    throw PerceptionError(ErrorCode::kImageSize, "mask",
                          std::to_string(mask.width) + "x" + std::to_string(mask.height),
                          "mask size differs from the image's " + std::to_string(image.width) +
                              "x" + std::to_string(image.height));
  }
}

void check_distance(double d) {
  if (!(d >= 1.0 && d <= 50.0))
    throw PerceptionError(ErrorCode::kBadOption, "max_distance_px", std::to_string(d),
                          "must be in [1, 50]");
}

void check_palette(const std::vector<Eigen::Vector3d>& palette, std::size_t max) {
  if (palette.empty() || palette.size() > max) {
    throw PerceptionError(ErrorCode::kBadOption, "palette",
                          std::to_string(palette.size()) + " colours",
                          "need 1-" + std::to_string(max) + " colours");
  }
}

// Half-width of the disc of radius d at each row offset dy (index dy + r).
std::vector<int> disc_half_widths(double d) {
  const int r = static_cast<int>(std::floor(d));
  std::vector<int> w(static_cast<std::size_t>(2 * r + 1));
  for (int dy = -r; dy <= r; ++dy)
    w[static_cast<std::size_t>(dy + r)] =
        static_cast<int>(std::floor(std::sqrt(d * d - dy * dy) + 1e-9));
  return w;
}

std::uint8_t nearest(const std::uint8_t* px, const std::vector<Eigen::Vector3d>& palette) {
  const Eigen::Vector3d c(px[0] / 255.0, px[1] / 255.0, px[2] / 255.0);
  std::size_t best = 0;
  double bd = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < palette.size(); ++k) {
    const double d = (palette[k] - c).squaredNorm();
    if (d < bd) bd = d, best = k;
  }
  return static_cast<std::uint8_t>(best);
}

}  // namespace

std::array<double, api::kHueBins> hue_histogram(const api::ImageRgb8& image,
                                                const api::ImageGray8& mask,
                                                const HueOptions& options) {
  check_rgb(image, "image");
  check_mask(image, mask);
  if (!(options.min_saturation >= 0 && options.min_saturation <= 1)) {
    throw PerceptionError(ErrorCode::kBadOption, "min_saturation",
                          std::to_string(options.min_saturation), "must be in [0, 1]");
  }
  if (!(options.min_value >= 0 && options.min_value <= 1)) {
    throw PerceptionError(ErrorCode::kBadOption, "min_value", std::to_string(options.min_value),
                          "must be in [0, 1]");
  }
  std::array<double, api::kHueBins> h{};
  std::size_t in_region = 0, counted = 0;
  for (std::size_t i = 0; i < mask.data.size(); ++i) {
    if (!mask.data[i]) continue;
    ++in_region;
    const std::uint8_t* p = &image.data[3 * i];
    const double r = p[0] / 255.0, g = p[1] / 255.0, b = p[2] / 255.0;
    const double mx = std::max({r, g, b}), mn = std::min({r, g, b}), c = mx - mn;
    if (mx < options.min_value || mx <= 0 || c / mx < options.min_saturation || c <= 0) continue;
    double hue;  // degrees in [0, 360)
    if (mx == r)
      hue = 60.0 * std::fmod((g - b) / c + 6.0, 6.0);
    else if (mx == g)
      hue = 60.0 * ((b - r) / c + 2.0);
    else
      hue = 60.0 * ((r - g) / c + 4.0);
    const int bin = std::min(api::kHueBins - 1, static_cast<int>(hue / (360.0 / api::kHueBins)));
    h[static_cast<std::size_t>(bin)] += 1;
    ++counted;
  }
  if (in_region == 0)
    throw PerceptionError(ErrorCode::kEmptyRegion, "mask", "0 pixels", "the region has no pixel");
  if (counted == 0) {
    throw PerceptionError(
        ErrorCode::kNoSaturatedPixels, "mask", std::to_string(in_region) + " pixels",
        "no region pixel has saturation >= " + std::to_string(options.min_saturation) +
            " and value >= " + std::to_string(options.min_value));
  }
  for (double& v : h) v /= static_cast<double>(counted);
  return h;
}

std::vector<Eigen::Vector3d> kmeans_palette(const std::vector<const api::ImageRgb8*>& images,
                                            const std::vector<const api::ImageGray8*>& masks,
                                            int colours, std::uint64_t seed, int iterations,
                                            std::size_t max_samples) {
  if (colours < 1 || colours > 32)
    throw PerceptionError(ErrorCode::kBadOption, "colours", std::to_string(colours),
                          "must be 1-32");
  if (images.size() != masks.size()) {
    throw PerceptionError(ErrorCode::kBadOption, "masks", std::to_string(masks.size()),
                          "need one mask per image (" + std::to_string(images.size()) + ")");
  }
  std::size_t total = 0;
  for (std::size_t k = 0; k < images.size(); ++k) {
    check_rgb(*images[k], "images");
    if (!masks[k]->empty()) check_mask(*images[k], *masks[k]);
    for (std::size_t i = 0; i < images[k]->pixels(); ++i)
      total += masks[k]->empty() || masks[k]->data[i] ? 1 : 0;
  }
  if (total < static_cast<std::size_t>(colours)) {
    throw PerceptionError(ErrorCode::kEmptyRegion, "masks", std::to_string(total) + " pixels",
                          "fewer pixels than colours");
  }
  const std::size_t stride =
      std::max<std::size_t>(1, total / std::max<std::size_t>(1, max_samples));
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(total / stride + 1);
  std::size_t n = 0;
  for (std::size_t k = 0; k < images.size(); ++k) {
    for (std::size_t i = 0; i < images[k]->pixels(); ++i) {
      if (!(masks[k]->empty() || masks[k]->data[i])) continue;
      if (n++ % stride) continue;
      const std::uint8_t* p = &images[k]->data[3 * i];
      pts.emplace_back(p[0] / 255.0, p[1] / 255.0, p[2] / 255.0);
    }
  }
  // k-means++ seeding.
  std::mt19937_64 rng(seed);
  std::vector<Eigen::Vector3d> centres;
  centres.push_back(pts[std::uniform_int_distribution<std::size_t>(0, pts.size() - 1)(rng)]);
  std::vector<double> d2(pts.size(), std::numeric_limits<double>::infinity());
  while (centres.size() < static_cast<std::size_t>(colours)) {
    double sum = 0;
    for (std::size_t i = 0; i < pts.size(); ++i)
      sum += d2[i] = std::min(d2[i], (pts[i] - centres.back()).squaredNorm());
    std::size_t pick = 0;
    if (sum > 0) {
      double t = std::uniform_real_distribution<double>(0, sum)(rng);
      for (pick = 0; pick + 1 < pts.size(); ++pick) {
        if ((t -= d2[pick]) <= 0) break;
      }
    } else {
      pick = std::uniform_int_distribution<std::size_t>(0, pts.size() - 1)(rng);
    }
    centres.push_back(pts[pick]);
  }
  std::vector<std::size_t> assign(pts.size(), 0);
  for (int it = 0; it < iterations; ++it) {
    std::vector<Eigen::Vector3d> sum(centres.size(), Eigen::Vector3d::Zero());
    std::vector<std::size_t> cnt(centres.size(), 0);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      double bd = std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k < centres.size(); ++k) {
        const double d = (pts[i] - centres[k]).squaredNorm();
        if (d < bd) bd = d, assign[i] = k;
      }
      sum[assign[i]] += pts[i];
      ++cnt[assign[i]];
    }
    for (std::size_t k = 0; k < centres.size(); ++k) {
      if (cnt[k]) centres[k] = sum[k] / static_cast<double>(cnt[k]);
    }
  }
  return centres;
}

void quantise(const api::ImageRgb8& image, const std::vector<Eigen::Vector3d>& palette,
              api::ImageGray8& out) {
  check_rgb(image, "image");
  check_palette(palette, 255);
  if (out.width != image.width || out.height != image.height || out.channels != 1 ||
      out.data.size() != image.pixels()) {
    out = api::ImageGray8(image.width, image.height, 1);
  }
  for (std::size_t i = 0; i < image.pixels(); ++i)
    out.data[i] = nearest(&image.data[3 * i], palette);
}

api::ColourCooccurrence region_cch(const api::ImageRgb8& image, const api::ImageGray8& mask,
                                   const std::vector<Eigen::Vector3d>& palette,
                                   double max_distance_px) {
  check_rgb(image, "image");
  check_mask(image, mask);
  check_distance(max_distance_px);
  api::ImageGray8 idx;
  quantise(image, palette, idx);
  const std::size_t nc = palette.size();
  api::ColourCooccurrence h;
  h.palette = palette;
  h.max_distance_px = max_distance_px;
  h.counts.assign(nc * nc, 0.0);
  const auto hw = disc_half_widths(max_distance_px);
  const int r = static_cast<int>(hw.size() / 2);
  double total = 0;
  for (int v = 0; v < image.height; ++v) {
    for (int u = 0; u < image.width; ++u) {
      if (!mask.at(u, v)) continue;
      const std::size_t ci = idx.at(u, v);
      for (int dy = -r; dy <= r; ++dy) {
        const int y = v + dy;
        if (y < 0 || y >= image.height) continue;
        const int w = hw[static_cast<std::size_t>(dy + r)];
        for (int x = std::max(0, u - w); x <= std::min(image.width - 1, u + w); ++x) {
          if ((x == u && dy == 0) || !mask.at(x, y)) continue;
          h.counts[ci * nc + idx.at(x, y)] += 1;
          total += 1;
        }
      }
    }
  }
  if (total == 0)
    throw PerceptionError(ErrorCode::kEmptyRegion, "mask", "0 pixel pairs",
                          "the region has no pixel pair within d_max");
  for (double& c : h.counts) c /= total;
  return h;
}

double cch_intersection(const api::ColourCooccurrence& a, const api::ColourCooccurrence& b) {
  if (a.counts.size() != b.counts.size()) {
    throw PerceptionError(
        ErrorCode::kBadOption, "counts",
        std::to_string(a.counts.size()) + " vs " + std::to_string(b.counts.size()),
        "CCHs of different palettes");
  }
  double s = 0;
  for (std::size_t i = 0; i < a.counts.size(); ++i) s += std::min(a.counts[i], b.counts[i]);
  return s;
}

CchScanner::CchScanner(std::vector<Eigen::Vector3d> palette, double max_distance_px,
                       ScanOptions scan)
    : palette_(std::move(palette)), max_distance_(max_distance_px), scan_(scan) {
  check_palette(palette_, 16);
  check_distance(max_distance_);
  set_scan(scan_);
  half_width_ = disc_half_widths(max_distance_);
}

void CchScanner::set_scan(const ScanOptions& scan) {
  if (scan.window_width < 1)
    throw PerceptionError(ErrorCode::kBadOption, "window_width", std::to_string(scan.window_width),
                          "must be >= 1");
  if (scan.window_height < 1)
    throw PerceptionError(ErrorCode::kBadOption, "window_height",
                          std::to_string(scan.window_height), "must be >= 1");
  if (scan.step < 1)
    throw PerceptionError(ErrorCode::kBadOption, "step", std::to_string(scan.step), "must be >= 1");
  if (!index_.empty() && (index_.width < scan.window_width || index_.height < scan.window_height)) {
    throw PerceptionError(
        ErrorCode::kImageSize, "window_width",
        std::to_string(scan.window_width) + "x" + std::to_string(scan.window_height),
        "larger than the image set");
  }
  scan_ = scan;
}

void CchScanner::set_image(const api::ImageRgb8& image, const api::ImageGray8* mask) {
  check_rgb(image, "image");
  if (mask != nullptr) check_mask(image, *mask);
  if (image.width < scan_.window_width || image.height < scan_.window_height) {
    throw PerceptionError(ErrorCode::kImageSize, "image",
                          std::to_string(image.width) + "x" + std::to_string(image.height),
                          "smaller than the search window");
  }
  quantise(image, palette_, index_);
  // Pixels outside the mask take an index no colour has: they count
  // neither as a pair's first pixel nor as a neighbour.
  if (mask != nullptr) {
    for (std::size_t i = 0; i < index_.data.size(); ++i) {
      if (mask->data[i] == 0) index_.data[i] = kOutside;
    }
  }
  const int w = image.width, h = image.height;
  const int r = static_cast<int>(half_width_.size() / 2);
  const std::size_t nc = palette_.size(), nc2 = nc * nc, W1 = static_cast<std::size_t>(w) + 1;
  const std::size_t W = static_cast<std::size_t>(w), H = static_cast<std::size_t>(h);
  // Row prefix counts per colour, padded by r on both sides so that the disc
  // rows need no clipping: row_prefix_[(c * h + v) * P + r + x] = pixels of
  // colour c in row v left of x (x clamped to [0, w]).
  const std::size_t P = W1 + 2 * static_cast<std::size_t>(r);
  row_prefix_.resize(nc * H * P);
  for (std::size_t c = 0; c < nc; ++c) {
    for (int v = 0; v < h; ++v) {
      std::int32_t* rp = &row_prefix_[(c * H + static_cast<std::size_t>(v)) * P];
      const std::uint8_t* src = index_.row(v);
      std::fill(rp, rp + r + 1, 0);
      for (int u = 0; u < w; ++u) rp[r + u + 1] = rp[r + u] + (src[u] == c ? 1 : 0);
      std::fill(rp + r + w + 1, rp + P, rp[r + w]);
    }
  }
  // Per colour j and pixel p: #{q in disc(p), colour(q) = j} (p itself included).
  neighbours_.assign(nc * H * W, 0);
  for (int v = 0; v < h; ++v) {
    for (int dy = -r; dy <= r; ++dy) {
      const int y = v + dy;
      if (y < 0 || y >= h) continue;
      const int hw = half_width_[static_cast<std::size_t>(dy + r)];
      for (std::size_t c = 0; c < nc; ++c) {
        const std::int32_t* rp = &row_prefix_[(c * H + static_cast<std::size_t>(y)) * P] + r;
        std::int32_t* cnt = &neighbours_[(c * H + static_cast<std::size_t>(v)) * W];
        for (int u = 0; u < w; ++u) cnt[u] += rp[u + hw + 1] - rp[u - hw];
      }
    }
  }
  // Integral images of the per-pixel pair counts f_p(i, j) = [colour(p) = i] * #{q in disc(p), q !=
  // p, colour(q) = j}.
  integral_.resize((H + 1) * W1 * nc2);
  std::fill(integral_.begin(), integral_.begin() + static_cast<std::ptrdiff_t>(W1 * nc2), 0);
  std::vector<std::int32_t> row_sum(nc2);
  for (int v = 0; v < h; ++v) {
    std::fill(row_sum.begin(), row_sum.end(), 0);
    std::int32_t* out_row = &integral_[(static_cast<std::size_t>(v) + 1) * W1 * nc2];
    const std::int32_t* up_row = out_row - W1 * nc2;
    std::fill(out_row, out_row + nc2, 0);
    const std::uint8_t* src = index_.row(v);
    for (int u = 0; u < w; ++u) {
      std::int32_t* out = out_row + (static_cast<std::size_t>(u) + 1) * nc2;
      const std::int32_t* up = up_row + (static_cast<std::size_t>(u) + 1) * nc2;
      const std::size_t ci = src[u];
      if (ci == kOutside) {
        for (std::size_t k = 0; k < nc2; ++k) out[k] = up[k] + row_sum[k];
        continue;
      }
      for (std::size_t j = 0; j < nc; ++j)
        row_sum[ci * nc + j] +=
            neighbours_[(j * H + static_cast<std::size_t>(v)) * W + static_cast<std::size_t>(u)];
      row_sum[ci * nc + ci] -= 1;  // not the pixel with itself
      for (std::size_t k = 0; k < nc2; ++k) out[k] = up[k] + row_sum[k];
    }
  }
}

void CchScanner::check_model(const api::ColourCooccurrence& model, VoteMatrix& out) const {
  const std::size_t nc = palette_.size();
  if (model.counts.size() != nc * nc) {
    throw PerceptionError(ErrorCode::kBadOption, "model.counts",
                          std::to_string(model.counts.size()),
                          "need palette^2 = " + std::to_string(nc * nc) + " counts");
  }
  if (index_.empty())
    throw PerceptionError(ErrorCode::kBadOption, "image", "(none)", "call set_image() first");
  out.scan = scan_;
  out.cols = (index_.width - scan_.window_width) / scan_.step + 1;
  out.rows = (index_.height - scan_.window_height) / scan_.step + 1;
  out.votes.resize(static_cast<std::size_t>(out.cols) * static_cast<std::size_t>(out.rows));
}

void CchScanner::votes(const api::ColourCooccurrence& model, VoteMatrix& out) const {
  check_model(model, out);
  const std::size_t nc2 = palette_.size() * palette_.size(),
                    W1 = static_cast<std::size_t>(index_.width) + 1;
  for (int r = 0; r < out.rows; ++r) {
    for (int c = 0; c < out.cols; ++c) {
      const std::size_t u0 = static_cast<std::size_t>(c * scan_.step),
                        v0 = static_cast<std::size_t>(r * scan_.step);
      const std::size_t u1 = u0 + static_cast<std::size_t>(scan_.window_width),
                        v1 = v0 + static_cast<std::size_t>(scan_.window_height);
      const std::int32_t* a = &integral_[(v1 * W1 + u1) * nc2];
      const std::int32_t* b = &integral_[(v0 * W1 + u1) * nc2];
      const std::int32_t* d = &integral_[(v1 * W1 + u0) * nc2];
      const std::int32_t* e = &integral_[(v0 * W1 + u0) * nc2];
      double total = 0;
      for (std::size_t k = 0; k < nc2; ++k) total += a[k] - b[k] - d[k] + e[k];
      double s = 0;
      if (total > 0) {
        for (std::size_t k = 0; k < nc2; ++k)
          s += std::min(model.counts[k], (a[k] - b[k] - d[k] + e[k]) / total);
      }
      out.votes[static_cast<std::size_t>(r) * static_cast<std::size_t>(out.cols) +
                static_cast<std::size_t>(c)] = s;
    }
  }
}

void CchScanner::votes_naive(const api::ColourCooccurrence& model, VoteMatrix& out) const {
  check_model(model, out);
  const std::size_t nc = palette_.size();
  const int w = index_.width, h = index_.height, rad = static_cast<int>(half_width_.size() / 2);
  std::vector<double> counts(nc * nc);
  for (int r = 0; r < out.rows; ++r) {
    for (int c = 0; c < out.cols; ++c) {
      std::fill(counts.begin(), counts.end(), 0.0);
      double total = 0;
      for (int v = r * scan_.step; v < r * scan_.step + scan_.window_height; ++v) {
        for (int u = c * scan_.step; u < c * scan_.step + scan_.window_width; ++u) {
          const std::size_t ci = index_.at(u, v);
          if (ci == kOutside) continue;
          for (int dy = -rad; dy <= rad; ++dy) {
            const int y = v + dy;
            if (y < 0 || y >= h) continue;
            const int hw = half_width_[static_cast<std::size_t>(dy + rad)];
            for (int x = std::max(0, u - hw); x <= std::min(w - 1, u + hw); ++x) {
              if ((x == u && dy == 0) || index_.at(x, y) == kOutside) continue;
              counts[ci * nc + index_.at(x, y)] += 1;
              total += 1;
            }
          }
        }
      }
      double s = 0;
      if (total > 0) {
        for (std::size_t k = 0; k < counts.size(); ++k)
          s += std::min(model.counts[k], counts[k] / total);
      }
      out.votes[static_cast<std::size_t>(r) * static_cast<std::size_t>(out.cols) +
                static_cast<std::size_t>(c)] = s;
    }
  }
}

Localisation localise(const VoteMatrix& votes, double grow_fraction) {
  if (votes.votes.empty() || votes.cols <= 0 || votes.rows <= 0) {
    throw PerceptionError(ErrorCode::kBadOption, "votes", "empty", "the vote matrix has no cell");
  }
  if (!(grow_fraction > 0 && grow_fraction <= 1)) {
    throw PerceptionError(ErrorCode::kBadOption, "grow_fraction", std::to_string(grow_fraction),
                          "must be in (0, 1]");
  }
  const auto peak_it = std::max_element(votes.votes.begin(), votes.votes.end());
  const auto peak = static_cast<std::size_t>(peak_it - votes.votes.begin());
  // Threshold above the matrix's median vote (the background's level), so
  // that a model whose colours the background shares does not flood it.
  std::vector<double> sorted = votes.votes;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2),
                   sorted.end());
  const double base = sorted[sorted.size() / 2];
  const double limit = base + grow_fraction * (*peak_it - base);
  std::vector<char> seen(votes.votes.size(), 0);
  std::vector<std::size_t> stack{peak};
  seen[peak] = 1;
  Localisation out;
  out.peak_vote = *peak_it;
  out.background_vote = base;
  double wsum = 0;
  Eigen::Vector2d acc = Eigen::Vector2d::Zero();
  const auto cols = static_cast<std::size_t>(votes.cols);
  while (!stack.empty()) {
    const std::size_t k = stack.back();
    stack.pop_back();
    const int c = static_cast<int>(k % cols), r = static_cast<int>(k / cols);
    acc += votes.votes[k] * votes.window_centre(c, r);
    wsum += votes.votes[k];
    ++out.cells;
    const std::array<std::pair<int, int>, 4> nb{{{c - 1, r}, {c + 1, r}, {c, r - 1}, {c, r + 1}}};
    for (const auto& [x, y] : nb) {
      if (x < 0 || y < 0 || x >= votes.cols || y >= votes.rows) continue;
      const std::size_t q = static_cast<std::size_t>(y) * cols + static_cast<std::size_t>(x);
      if (seen[q] || votes.votes[q] < limit) continue;
      seen[q] = 1;
      stack.push_back(q);
    }
  }
  out.pixel =
      wsum > 0 ? Eigen::Vector2d(acc / wsum)
               : votes.window_centre(static_cast<int>(peak % cols), static_cast<int>(peak / cols));
  return out;
}

Localisation localise_over_scales(CchScanner& scanner, const api::ColourCooccurrence& model,
                                  const ScanOptions& window, const std::vector<double>& scales,
                                  double grow_fraction, VoteMatrix& votes) {
  if (scales.empty())
    throw PerceptionError(ErrorCode::kBadOption, "scales", "(none)",
                          "need at least one window scale");
  Localisation best;
  VoteMatrix trial;
  ScanOptions best_scan = window;
  bool first = true;
  double best_score = 0;
  for (const double s : scales) {
    if (!(s > 0))
      throw PerceptionError(ErrorCode::kBadOption, "scales", std::to_string(s),
                            "window scales must be > 0");
    ScanOptions scan = window;
    scan.window_width = std::clamp(static_cast<int>(std::lround(s * window.window_width)), 1,
                                   std::max(1, scanner.image_width()));
    scan.window_height = std::clamp(static_cast<int>(std::lround(s * window.window_height)), 1,
                                    std::max(1, scanner.image_height()));
    scanner.set_scan(scan);
    scanner.votes(model, trial);
    const Localisation l = localise(trial, grow_fraction);
    // How far the peak stands above this window size's background level,
    // as a fraction of the room above it: larger windows average more of
    // the image, which raises every vote, the background's too.
    const double score =
        l.background_vote < 1 ? (l.peak_vote - l.background_vote) / (1 - l.background_vote) : 0;
    if (first || score > best_score) {
      best_score = score;
      best = l;
      best_scan = scan;
      std::swap(votes, trial);
      first = false;
    }
  }
  scanner.set_scan(best_scan);
  return best;
}

Eigen::Matrix3d homography_from_points(const std::array<Eigen::Vector2d, 4>& screen,
                                       const std::array<Eigen::Vector2d, 4>& table) {
  for (int a = 0; a < 4; ++a) {
    for (int b = a + 1; b < 4; ++b) {
      for (int c = b + 1; c < 4; ++c) {
        const Eigen::Vector2d p =
            screen[static_cast<std::size_t>(b)] - screen[static_cast<std::size_t>(a)];
        const Eigen::Vector2d q =
            screen[static_cast<std::size_t>(c)] - screen[static_cast<std::size_t>(a)];
        if (std::abs(p.x() * q.y() - p.y() * q.x()) <
            1e-9 * (1 + p.squaredNorm() + q.squaredNorm())) {
          throw PerceptionError(
              ErrorCode::kBadOption, "screen",
              "points " + std::to_string(a) + ", " + std::to_string(b) + ", " + std::to_string(c),
              "three of the four correspondences lie in a line");
        }
      }
    }
  }
  Eigen::Matrix<double, 8, 8> m = Eigen::Matrix<double, 8, 8>::Zero();
  Eigen::Matrix<double, 8, 1> rhs;
  for (int i = 0; i < 4; ++i) {
    const double x = screen[static_cast<std::size_t>(i)].x(),
                 y = screen[static_cast<std::size_t>(i)].y();
    const double X = table[static_cast<std::size_t>(i)].x(),
                 Y = table[static_cast<std::size_t>(i)].y();
    m.row(2 * i) << x, y, 1, 0, 0, 0, -x * X, -y * X;
    m.row(2 * i + 1) << 0, 0, 0, x, y, 1, -x * Y, -y * Y;
    rhs(2 * i) = X;
    rhs(2 * i + 1) = Y;
  }
  const Eigen::Matrix<double, 8, 1> s = m.fullPivLu().solve(rhs);
  Eigen::Matrix3d h;
  h << s(0), s(1), s(2), s(3), s(4), s(5), s(6), s(7), 1.0;
  return h;
}

Eigen::Vector2d apply_homography(const Eigen::Matrix3d& h, const Eigen::Vector2d& screen) {
  const Eigen::Vector3d p = h * screen.homogeneous();
  return p.head<2>() / p.z();
}

}  // namespace pbd::perception
