#include "pbd/perception/scene/evaluation.hpp"

#include <cmath>
#include <unordered_set>

#include "pbd/perception/error/error.hpp"

namespace pbd::perception {

DepthScore& DepthScore::operator+=(const DepthScore& o) noexcept {
  truth_pixels += o.truth_pixels;
  estimated += o.estimated;
  bad += o.bad;
  abs_depth_error_sum_m += o.abs_depth_error_sum_m;
  spurious += o.spurious;
  return *this;
}

DepthScore score_depth(const DepthFrame& estimate, const api::DepthImage& truth,
                       const api::StereoRig& rig, double min_range_m, double max_range_m,
                       double threshold_px) {
  if (estimate.depth.width != truth.width || estimate.depth.height != truth.height) {
    throw PerceptionError(ErrorCode::kImageSize, "truth",
                          std::to_string(truth.width) + "x" + std::to_string(truth.height),
                          "differs from the estimate's size");
  }
  DepthScore s;
  const double fb = rig.left.fx * rig.baseline_m();
  for (std::size_t i = 0; i < truth.data.size(); ++i) {
    const float zt = truth.data[i];
    const float ze = estimate.depth.data[i];
    const bool in_range = std::isfinite(zt) && zt >= min_range_m && zt <= max_range_m;
    const bool has = std::isfinite(ze);
    if (!in_range) {
      s.spurious += has ? 1 : 0;
      continue;
    }
    ++s.truth_pixels;
    if (!has) continue;
    ++s.estimated;
    const double de =
        std::isfinite(estimate.disparity.data[i]) ? estimate.disparity.data[i] : fb / ze;
    if (std::abs(de - fb / zt) > threshold_px) ++s.bad;
    s.abs_depth_error_sum_m += std::abs(static_cast<double>(ze) - zt);
  }
  return s;
}

double mask_iou(const api::ImageGray8& a, const api::ImageGray8& b) {
  if (a.width != b.width || a.height != b.height) {
    throw PerceptionError(ErrorCode::kImageSize, "b",
                          std::to_string(b.width) + "x" + std::to_string(b.height),
                          "masks differ in size");
  }
  std::size_t inter = 0, uni = 0;
  for (std::size_t i = 0; i < a.data.size(); ++i) {
    const bool x = a.data[i] != 0, y = b.data[i] != 0;
    inter += (x && y) ? 1 : 0;
    uni += (x || y) ? 1 : 0;
  }
  return uni ? double(inter) / double(uni) : 0.0;
}

api::ImageGray8 label_mask(const api::LabelImage& labels, std::uint16_t id) {
  api::ImageGray8 m(labels.width, labels.height, 1, 0);
  for (std::size_t i = 0; i < labels.data.size(); ++i) m.data[i] = labels.data[i] == id ? 255 : 0;
  return m;
}

namespace {

struct KeyHash {
  std::size_t operator()(const Eigen::Vector3i& k) const noexcept {
    return (static_cast<std::size_t>(static_cast<std::uint32_t>(k.x())) * 73856093U) ^
           (static_cast<std::size_t>(static_cast<std::uint32_t>(k.y())) * 19349663U) ^
           (static_cast<std::size_t>(static_cast<std::uint32_t>(k.z())) * 83492791U);
  }
};
using KeySet = std::unordered_set<Eigen::Vector3i, KeyHash>;

std::size_t near_count(const std::vector<Eigen::Vector3i>& from, const KeySet& to, int tol) {
  std::size_t n = 0;
  for (const auto& k : from) {
    bool found = false;
    for (int dx = -tol; dx <= tol && !found; ++dx) {
      for (int dy = -tol; dy <= tol && !found; ++dy) {
        for (int dz = -tol; dz <= tol && !found; ++dz)
          found = to.count(k + Eigen::Vector3i(dx, dy, dz)) > 0;
      }
    }
    n += found ? 1 : 0;
  }
  return n;
}

}  // namespace

VoxelAgreement compare_voxels(const std::vector<Eigen::Vector3i>& estimated,
                              const std::vector<Eigen::Vector3i>& truth, int tolerance) {
  const KeySet e(estimated.begin(), estimated.end()), t(truth.begin(), truth.end());
  VoxelAgreement a;
  a.estimated = e.size();
  a.truth = t.size();
  const std::vector<Eigen::Vector3i> eu(e.begin(), e.end()), tu(t.begin(), t.end());
  a.matched = near_count(eu, t, tolerance);
  a.recalled = near_count(tu, e, tolerance);
  return a;
}

}  // namespace pbd::perception
