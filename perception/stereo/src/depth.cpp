#include "pbd/perception/stereo/depth.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "cv_image.hpp"
#include "pbd/perception/error/error.hpp"
#include "range_sgm.hpp"

namespace pbd::perception {
namespace {
// Matcher::kRangeSgm's penalties when DepthOptions leaves them at 0 (tuned on
// training scenes, seeds below 1000).
constexpr int kRangeSgmP1 = 12;
constexpr int kRangeSgmP2 = 16;
}  // namespace

void check_rectified(const api::StereoRig& rig) {
  const auto& l = rig.left;
  const auto& r = rig.right;
  if (l.width <= 0 || l.height <= 0) {
    throw PerceptionError(ErrorCode::kCalibrationInconsistent, "rig.left.width",
                          std::to_string(l.width) + "x" + std::to_string(l.height),
                          "image size must be positive");
  }
  if (!(l.fx > 0) || !(l.fy > 0)) {
    throw PerceptionError(ErrorCode::kCalibrationInconsistent, "rig.left.fx", std::to_string(l.fx),
                          "focal lengths must be positive");
  }
  if (l.width != r.width || l.height != r.height || l.fx != r.fx || l.fy != r.fy || l.cx != r.cx ||
      l.cy != r.cy) {
    throw PerceptionError(ErrorCode::kCalibrationInconsistent, "rig.right", "",
                          "a rectified pair has the same intrinsics and size in both cameras");
  }
  const Eigen::Vector3d t = rig.left_from_right.translation();
  if (!(t.x() > 0)) {
    throw PerceptionError(ErrorCode::kCalibrationInconsistent, "rig.left_from_right.x",
                          std::to_string(t.x()),
                          "the right camera must be to the right of the left one (baseline > 0)");
  }
  if (!rig.left_from_right.linear().isIdentity(1e-6) || std::abs(t.y()) > 1e-6 * t.x() ||
      std::abs(t.z()) > 1e-6 * t.x()) {
    throw PerceptionError(ErrorCode::kCalibrationInconsistent, "rig.left_from_right", "",
                          "a rectified pair differs by a translation along x only");
  }
}

struct StereoDepth::Impl {
  api::StereoRig rig;
  DepthOptions opt;
  int min_d = 0, num_d = 16;
  cv::Ptr<cv::StereoMatcher> matcher;     // the OpenCV matchers
  std::unique_ptr<detail::RangeSgm> sgm;  // Matcher::kRangeSgm
  cv::Mat grey_l, grey_r, disp, disp_med, speckle_buf;
  std::vector<std::int16_t>
      best;  // per stripe, per right-image column: largest disparity (x16) that lands there
  float fb = 0;
};

StereoDepth::StereoDepth(const api::StereoRig& rig, DepthOptions options)
    : impl_(std::make_unique<Impl>()) {
  check_rectified(rig);
  if (!(options.min_range_m > 0) || !(options.max_range_m > options.min_range_m)) {
    throw PerceptionError(
        ErrorCode::kBadOption, "min_range_m",
        std::to_string(options.min_range_m) + "-" + std::to_string(options.max_range_m),
        "need 0 < min_range_m < max_range_m");
  }
  const int bs = options.block_size;
  const bool bm = options.matcher == Matcher::kBlock;
  if (options.matcher != Matcher::kOpenCvDefault &&
      (bs % 2 == 0 || bs < (bm ? 5 : 1) || bs > (bm ? 51 : 11))) {
    throw PerceptionError(ErrorCode::kBadOption, "block_size", std::to_string(bs),
                          bm ? "must be odd, 5-51" : "must be odd, 1-11");
  }
  auto& m = *impl_;
  m.rig = rig;
  m.opt = options;
  m.fb = static_cast<float>(rig.left.fx * rig.baseline_m());
  // Search only the disparities of the valid range: the least multiple of 16
  // that covers it with a pixel to spare at the near end; what the rounding
  // leaves over goes to the far end, so that surfaces just beyond the range
  // match where they are (and are gated out) instead of piling up at the
  // search's edge inside the range.
  const double d_far = rig.disparity_at(options.max_range_m),
               d_near = rig.disparity_at(options.min_range_m);
  const int d_max = static_cast<int>(std::ceil(d_near)) + 1;
  const int span = d_max - (static_cast<int>(std::floor(d_far)) - 1) + 1;
  m.num_d = ((span + 15) / 16) * 16;
  m.min_d = std::max(0, d_max + 1 - m.num_d);
  if (options.matcher == Matcher::kOpenCvDefault) {
    m.min_d = 0;
    m.num_d = ((static_cast<int>(std::ceil(d_near)) + 2 + 15) / 16) * 16;
    m.matcher = cv::StereoSGBM::create(0, m.num_d);
  } else if (options.matcher == Matcher::kRangeSgm) {
    detail::RangeSgmParams sp;
    sp.min_d = m.min_d;
    sp.num_d = m.num_d;
    sp.p1 = options.p1 > 0 ? options.p1 : kRangeSgmP1;
    sp.p2 = options.p2 > 0 ? options.p2 : kRangeSgmP2;
    sp.uniqueness_percent = options.uniqueness_percent;
    sp.prefilter_cap = options.prefilter_cap;
    sp.lr_max_diff = options.lr_max_diff_px;
    if (sp.p2 < sp.p1 || sp.p2 > 2000) {
      throw PerceptionError(ErrorCode::kBadOption, "p2", std::to_string(sp.p2),
                            "must be p1-2000 for the range SGM");
    }
    if (sp.prefilter_cap < 1 || sp.prefilter_cap > 63) {
      throw PerceptionError(ErrorCode::kBadOption, "prefilter_cap",
                            std::to_string(sp.prefilter_cap), "must be 1-63");
    }
    if (sp.uniqueness_percent < 0 || sp.uniqueness_percent > 99) {
      throw PerceptionError(ErrorCode::kBadOption, "uniqueness_percent",
                            std::to_string(sp.uniqueness_percent), "must be 0-99");
    }
    m.sgm = std::make_unique<detail::RangeSgm>(rig.left.width, rig.left.height, sp);
  } else if (bm) {
    auto b = cv::StereoBM::create(m.num_d, bs);
    b->setMinDisparity(m.min_d);
    b->setUniquenessRatio(options.uniqueness_percent);
    b->setDisp12MaxDiff(-1);  // our own check below, the same for every matcher
    b->setSpeckleWindowSize(options.speckle_window_px);
    b->setSpeckleRange(options.speckle_range_px);
    b->setPreFilterCap(std::min(options.prefilter_cap, 63));
    b->setTextureThreshold(5);
    m.matcher = b;
  } else {
    const int p1 = options.p1 > 0 ? options.p1 : 8 * bs * bs;
    const int p2 = options.p2 > 0 ? options.p2 : 32 * bs * bs;
    // disp12MaxDiff -1: OpenCV's 3-way mode ignores it anyway; the left-right check is ours
    // (compute()).
    m.matcher = cv::StereoSGBM::create(
        m.min_d, m.num_d, bs, p1, p2, -1, options.prefilter_cap, options.uniqueness_percent,
        options.speckle_window_px, options.speckle_range_px,
        options.three_way ? cv::StereoSGBM::MODE_SGBM_3WAY : cv::StereoSGBM::MODE_SGBM);
  }
}

StereoDepth::~StereoDepth() = default;
StereoDepth::StereoDepth(StereoDepth&&) noexcept = default;
StereoDepth& StereoDepth::operator=(StereoDepth&&) noexcept = default;

DepthFrame StereoDepth::compute(const api::Image<std::uint8_t>& left,
                                const api::Image<std::uint8_t>& right) {
  DepthFrame f;
  compute(left, right, f);
  return f;
}

void StereoDepth::compute(const api::Image<std::uint8_t>& left,
                          const api::Image<std::uint8_t>& right, DepthFrame& out) {
  auto& m = *impl_;
  detail::check_pair(left, right, "left", "right");
  if (left.width != m.rig.left.width || left.height != m.rig.left.height) {
    throw PerceptionError(ErrorCode::kImageSize, "left",
                          std::to_string(left.width) + "x" + std::to_string(left.height),
                          "the rig's images are " + std::to_string(m.rig.left.width) + "x" +
                              std::to_string(m.rig.left.height));
  }
  const cv::Mat l = detail::view(left), r = detail::view(right);
  if (left.channels == 3) {
    cv::cvtColor(l, m.grey_l, cv::COLOR_RGB2GRAY);
    cv::cvtColor(r, m.grey_r, cv::COLOR_RGB2GRAY);
  } else {
    m.grey_l = l;
    m.grey_r = r;
  }
  if (m.sgm) {
    m.sgm->compute(m.grey_l, m.grey_r, m.disp);
    // A 3x3 median of the disparities, as OpenCV's SGBM does after matching:
    // lone wrong matches go, edges stay.
    cv::medianBlur(m.disp, m.disp_med, 3);
    std::swap(m.disp, m.disp_med);
    if (m.opt.speckle_window_px > 0) {
      cv::filterSpeckles(m.disp, (m.min_d - 1) * 16, m.opt.speckle_window_px,
                         16 * m.opt.speckle_range_px, m.speckle_buf);
    }
  } else {
    m.matcher->compute(m.grey_l, m.grey_r, m.disp);  // CV_16S, disparity * 16
  }

  const int w = left.width, h = left.height;
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (auto* im : {&out.disparity, &out.depth}) {
    im->width = w;
    im->height = h;
    im->channels = 1;
    im->data.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  }
  const float zmin = static_cast<float>(m.opt.min_range_m),
              zmax = static_cast<float>(m.opt.max_range_m);
  const auto invalid_raw = static_cast<std::int16_t>(std::max(0, (m.min_d - 1) * 16));
  // Left-right consistency from the left disparities alone (the uniqueness
  // constraint): each right-image pixel sees one surface, the nearest of those
  // left pixels that map onto it; a left pixel whose disparity is more than
  // lr_max_diff_px below that surface's is occluded in the right image (or a
  // wrong match) and is dropped. Same outcome as matching right-to-left and
  // comparing, for a fraction of the cost.
  const bool lr = m.opt.lr_max_diff_px >= 0 && m.opt.matcher != Matcher::kOpenCvDefault;
  const int tol16 = m.opt.lr_max_diff_px * 16;
  // Rows are independent: two stripes on OpenCV's pool (as the matcher),
  // each with its own column buffer and count.
  constexpr int kStripes = 2;
  m.best.resize(static_cast<std::size_t>(w) * kStripes);
  std::array<std::size_t, kStripes> valid_in{};
  cv::parallel_for_(cv::Range(0, kStripes), [&](const cv::Range& range) {
    for (int k = range.start; k < range.end; ++k) {
      std::int16_t* best =
          m.best.data() + static_cast<std::size_t>(k) * static_cast<std::size_t>(w);
      std::size_t valid = 0;
      for (int v = h * k / kStripes; v < h * (k + 1) / kStripes; ++v) {
        const auto* src = m.disp.ptr<std::int16_t>(v);
        if (lr) {
          std::fill(best, best + w, std::int16_t{0});
          for (int u = 0; u < w; ++u) {
            const std::int16_t raw = src[u];
            if (raw <= invalid_raw) continue;
            const int ur = u - ((raw + 8) >> 4);
            if (ur >= 0 && raw > best[ur]) best[ur] = raw;
          }
        }
        float* dd = out.disparity.row(v);
        float* zz = out.depth.row(v);
        for (int u = 0; u < w; ++u) {
          const std::int16_t raw = src[u];
          bool ok = raw > invalid_raw;
          if (ok && lr) {
            const int ur = u - ((raw + 8) >> 4);
            ok = ur >= 0 && raw + tol16 >= best[ur];
          }
          const float d = static_cast<float>(raw) * (1.0f / 16.0f);
          const float z = ok ? m.fb / d : 0.0f;
          if (!ok || z < zmin || z > zmax) {
            dd[u] = kNaN;
            // Seen, but beyond the range: +inf, so that the octomap can still
            // clear the free space up to the range along this pixel's ray.
            zz[u] = kNaN;
            if (ok && z > zmax) zz[u] = kInf;
            continue;
          }
          dd[u] = d;
          zz[u] = z;
          ++valid;
        }
      }
      valid_in[static_cast<std::size_t>(k)] = valid;
    }
  });
  std::size_t valid = 0;
  for (const std::size_t n : valid_in) valid += n;
  out.valid = valid;
  if (valid == 0) {
    throw PerceptionError(ErrorCode::kNoValidDisparity, "right",
                          std::to_string(w) + "x" + std::to_string(h),
                          "no pixel has a valid disparity in " + std::to_string(m.opt.min_range_m) +
                              "-" + std::to_string(m.opt.max_range_m) + " m");
  }
}

int StereoDepth::min_disparity() const noexcept { return impl_->min_d; }
int StereoDepth::num_disparities() const noexcept { return impl_->num_d; }
const api::StereoRig& StereoDepth::rig() const noexcept { return impl_->rig; }
const DepthOptions& StereoDepth::options() const noexcept { return impl_->opt; }

}  // namespace pbd::perception
