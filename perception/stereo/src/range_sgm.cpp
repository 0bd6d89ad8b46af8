#include "range_sgm.hpp"

#include <algorithm>
#include <stdexcept>

namespace pbd::perception::detail {
namespace {

using I16 = std::int16_t;
constexpr I16 kSentinel =
    0x3FFF;              // beyond the band: never the cheaper neighbour (+p1 stays in 16 bits)
constexpr int kPad = 8;  // a slot's band starts here (sentinel at kPad - 1 and kPad + num_d)
// Rows a stripe's paths from above start before its first row, so that its
// top row is matched almost as it would be with one stripe.
constexpr int kStripeOverlap = 8;

#define PBD_INLINE inline __attribute__((always_inline))

/// Minimum and maximum of each sample and the two half-way to its neighbours.
PBD_INLINE void half_sample_range(const I16* v, I16* lo, I16* hi, int w) {
  const auto at = [&](int i, int a, int b) {
    const I16 c = v[i], l = static_cast<I16>((c + v[a]) >> 1),
              r = static_cast<I16>((c + v[b]) >> 1);
    lo[i] = std::min(std::min(c, l), r);
    hi[i] = std::max(std::max(c, l), r);
  };
  at(0, 0, std::min(1, w - 1));
  for (int i = 1; i < w - 1; ++i) at(i, i - 1, i + 1);
  if (w > 1) at(w - 1, w - 2, w - 1);
}

/// One row of an image: clamped x-derivative (OpenCV's prefilter:
/// 2 * row + the rows above and below, capped to +-cap, shifted to 0..2cap;
/// cap at the first and last column) and intensity, then each one's minimum
/// and maximum over the pixel and its half-sample neighbours. `reversed`
/// writes column x at w - 1 - x.
PBD_INLINE void prefilter_row(const cv::Mat& grey, int y, bool reversed, int cap, I16* tmp, I16* f,
                              I16* f_min, I16* f_max, I16* raw, I16* raw_min, I16* raw_max) {
  const int w = grey.cols, h = grey.rows;
  const std::uint8_t* r0 = grey.ptr<std::uint8_t>(std::max(y - 1, 0));
  const std::uint8_t* r1 = grey.ptr<std::uint8_t>(y);
  const std::uint8_t* r2 = grey.ptr<std::uint8_t>(std::min(y + 1, h - 1));
  const I16 lo = static_cast<I16>(-cap), hi = static_cast<I16>(cap);
  tmp[0] = tmp[w - 1] = hi;
  for (int x = 1; x < w - 1; ++x) {
    const auto d = static_cast<I16>(2 * (r1[x + 1] - r1[x - 1]) + r0[x + 1] - r0[x - 1] +
                                    r2[x + 1] - r2[x - 1]);
    tmp[x] = static_cast<I16>(std::min(std::max(d, lo), hi) + cap);
  }
  if (reversed) {
    for (int x = 0; x < w; ++x) {
      f[w - 1 - x] = tmp[x];
      raw[w - 1 - x] = r1[x];
    }
  } else {
    for (int x = 0; x < w; ++x) {
      f[x] = tmp[x];
      raw[x] = r1[x];
    }
  }
  half_sample_range(f, f_min, f_max, w);
  half_sample_range(raw, raw_min, raw_max, w);
}

/// Birchfield-Tomasi dissimilarity of a left sample against a band of right ones.
PBD_INLINE I16 bt(I16 l, I16 l_min, I16 l_max, I16 r, I16 r_min, I16 r_max) {
  const I16 a =
      std::max<I16>(std::max<I16>(static_cast<I16>(l - r_max), static_cast<I16>(r_min - l)), 0);
  const I16 b =
      std::max<I16>(std::max<I16>(static_cast<I16>(r - l_max), static_cast<I16>(l_min - r)), 0);
  return std::min(a, b);
}

/// One step of a path: L(d) = C(d) + min(L'(d), L'(d+-1) + p1, min L' + p2) - min L'.
PBD_INLINE I16 path_value(I16 c, const I16* __restrict prev, int j, I16 prev_min, I16 jump,
                          I16 p1) {
  const I16 v =
      std::min<I16>(prev[j], static_cast<I16>(std::min<I16>(prev[j - 1], prev[j + 1]) + p1));
  return static_cast<I16>(c + std::min(v, jump) - prev_min);
}

/// The forward sweep at one pixel: the paths from the left (`a`) and from
/// above (`u`) in one loop; writes each L and its minimum and sets `sum` to
/// their sum.
PBD_INLINE void forward_step(const I16* __restrict c, const I16* __restrict a_prev, I16 a_prev_min,
                             I16* __restrict a_out, I16& a_min, const I16* __restrict u_prev,
                             I16 u_prev_min, I16* __restrict u_out, I16& u_min, I16* __restrict sum,
                             int n, I16 p1, I16 p2) {
  const I16 a_jump = static_cast<I16>(a_prev_min + p2), u_jump = static_cast<I16>(u_prev_min + p2);
  I16 ma = 0x7FFF, mu = 0x7FFF;
  for (int j = 0; j < n; ++j) {
    const I16 va = path_value(c[j], a_prev, j, a_prev_min, a_jump, p1);
    const I16 vu = path_value(c[j], u_prev, j, u_prev_min, u_jump, p1);
    a_out[j] = va;
    u_out[j] = vu;
    sum[j] = static_cast<I16>(va + vu);
    ma = std::min(ma, va);
    mu = std::min(mu, vu);
  }
  a_min = ma;
  u_min = mu;
}

/// The backward sweep at one pixel: the path from the right; adds it to
/// `sum` and returns the least (sum << 8 | disparity index), i.e. the least
/// sum and, of equals, the smallest index (one 32-bit min, which vectorises).
PBD_INLINE int backward_step(const I16* __restrict c, const I16* __restrict prev, I16 prev_min,
                             I16* __restrict out, I16& min_out, I16* __restrict sum, int n, I16 p1,
                             I16 p2) {
  const I16 jump = static_cast<I16>(prev_min + p2);
  I16 m = 0x7FFF;
  int key = 0x7FFFFFFF;
  for (int j = 0; j < n; ++j) {
    const I16 v = path_value(c[j], prev, j, prev_min, jump, p1);
    out[j] = v;
    m = std::min(m, v);
    const auto t = static_cast<I16>(sum[j] + v);
    sum[j] = t;
    key = std::min(key, (static_cast<int>(t) << 8) | j);
  }
  min_out = m;
  return key;
}

/// Rows [y_out, y_end) of the disparity over a band of N disparities (0:
/// b.p.num_d, not known at compile time); the paths from above start at
/// row y_first <= y_out.
template <int N>
PBD_INLINE void sweep_band(RangeSgm::Buffers& b, const cv::Mat& left, const cv::Mat& right,
                           cv::Mat& disp, int y_first, int y_out, int y_end) {
  const int w = b.w, n = N > 0 ? N : b.p.num_d, min_d = b.p.min_d, slot = b.slot;
  const I16 p1 = static_cast<I16>(b.p.p1), p2 = static_cast<I16>(b.p.p2);
  const I16 bad_cost = static_cast<I16>(2 * b.p.prefilter_cap + 64);  // above any real cost
  const int keep = 100 - b.p.uniqueness_percent;
  const auto invalid = static_cast<I16>((min_d - 1) * 16);
  const int x0 =
      std::min(min_d, w);  // no disparity of the band lands in the right image left of this
  I16* cost = b.cost.data();
  I16* sum = b.sum.data();
  const I16* zero = b.zero.data() + kPad;
  for (int y = y_first; y < y_end; ++y) {
    prefilter_row(left, y, false, b.p.prefilter_cap, b.tmp.data(), b.lf.data(), b.lf_min.data(),
                  b.lf_max.data(), b.lraw.data(), b.lraw_min.data(), b.lraw_max.data());
    prefilter_row(right, y, true, b.p.prefilter_cap, b.tmp.data(), b.rf.data(), b.rf_min.data(),
                  b.rf_max.data(), b.rraw.data(), b.rraw_min.data(), b.rraw_max.data());
    // Costs: left pixel x against right pixel x - d, i.e. reversed index
    // w - 1 - x + d, contiguous over the band.
    for (int x = x0; x < w; ++x) {
      I16* c = cost + static_cast<std::ptrdiff_t>(x) * n;
      const int k = w - 1 - x + min_d;
      const I16 lf = b.lf[x], lf_lo = b.lf_min[x], lf_hi = b.lf_max[x];
      const I16 lr = b.lraw[x], lr_lo = b.lraw_min[x], lr_hi = b.lraw_max[x];
      const I16 *rf = b.rf.data() + k, *rf_lo = b.rf_min.data() + k, *rf_hi = b.rf_max.data() + k;
      const I16 *rr = b.rraw.data() + k, *rr_lo = b.rraw_min.data() + k,
                *rr_hi = b.rraw_max.data() + k;
      for (int j = 0; j < n; ++j) {
        c[j] = static_cast<I16>(bt(lf, lf_lo, lf_hi, rf[j], rf_lo[j], rf_hi[j]) +
                                (bt(lr, lr_lo, lr_hi, rr[j], rr_lo[j], rr_hi[j]) >> 2));
      }
      for (int j = std::max(0, x - min_d + 1); j < n; ++j)
        c[j] = bad_cost;  // lands left of the right image
    }
    // Forward: the paths from the left and from above.
    const int cur = y & 1, prv = cur ^ 1;
    I16* up = b.up[cur].data();
    const I16* up_p = b.up[prv].data();
    I16* along = b.along.data();
    I16 along_min = 0;
    for (int x = x0; x < w; ++x) {
      const I16* c = cost + static_cast<std::ptrdiff_t>(x) * n;
      I16* s = sum + static_cast<std::ptrdiff_t>(x) * n;
      const std::ptrdiff_t at = static_cast<std::ptrdiff_t>(x) * slot + kPad;
      const int a = x & 1;
      const bool first = x == x0, top = y == y_first;
      // Path-buffer offsets in ptrdiff_t: a * slot is added to a pointer.
      const std::ptrdiff_t prev_slot = static_cast<std::ptrdiff_t>(a ^ 1) * slot + kPad;
      const std::ptrdiff_t this_slot = static_cast<std::ptrdiff_t>(a) * slot + kPad;
      forward_step(c, first ? zero : along + prev_slot, first ? I16{0} : along_min,
                   along + this_slot, along_min, top ? zero : up_p + at,
                   top ? I16{0} : b.up_min[prv][x], up + at, b.up_min[cur][x], s, n, p1, p2);
    }
    if (y < y_out) continue;  // a row that only starts the paths from above
    // Backward: the path from the right, then each pixel's sum is complete.
    I16* out = disp.ptr<I16>(y);
    std::fill(out, out + x0, invalid);
    std::fill(b.right_cost.begin(), b.right_cost.end(), I16{0x7FFF});
    std::fill(b.right_disp.begin(), b.right_disp.end(), I16{-1});
    for (int x = w - 1; x >= x0; --x) {
      const I16* c = cost + static_cast<std::ptrdiff_t>(x) * n;
      I16* s = sum + static_cast<std::ptrdiff_t>(x) * n;
      const int a = x & 1;
      const bool first = x == w - 1;
      const int key = backward_step(
          c, first ? zero : along + (static_cast<std::ptrdiff_t>(a ^ 1) * slot + kPad),
          first ? I16{0} : along_min, along + (static_cast<std::ptrdiff_t>(a) * slot + kPad),
          along_min, s, n, p1, p2);
      const int best = key & 0xFF;
      const I16 best_cost = static_cast<I16>(key >> 8);
      if (best > x - min_d) {  // the best lands left of the right image
        out[x] = invalid;
        continue;
      }
      if (keep < 100) {
        // Unique: every disparity but the best and its neighbours costs at
        // least best_cost * 100 / keep.
        I16 second = 0x7FFF;
        const auto near0 =
            static_cast<std::uint16_t>(1 - best);  // j + near0 <= 2: j is best or a neighbour
        for (int j = 0; j < n; ++j) {
          const I16 mask = static_cast<std::uint16_t>(j + near0) <= 2 ? I16{0x7FFF} : I16{0};
          second = std::min(second, static_cast<I16>(s[j] | mask));
        }
        if (second * keep < best_cost * 100) {
          out[x] = invalid;
          continue;
        }
      }
      // The right image's disparity from the same sums: each right pixel
      // takes the left pixel of least cost that lands on it.
      const int xr = x - min_d - best;
      if (b.right_cost[xr] > best_cost) {
        b.right_cost[xr] = best_cost;
        b.right_disp[xr] = static_cast<I16>(min_d + best);
      }
      int d16 = best * 16;
      if (best > 0 && best < n - 1) {
        const int denom = std::max(s[best - 1] + s[best + 1] - 2 * s[best], 1);
        d16 += ((s[best - 1] - s[best + 1]) * 16 + denom) / (denom * 2);
      }
      out[x] = static_cast<I16>(d16 + min_d * 16);
    }
    // Left-right consistency (OpenCV's SGBM does the same): a left pixel
    // whose disparity, rounded either way, lands on right pixels that see
    // other disparities is dropped.
    if (b.p.lr_max_diff >= 0) {
      for (int x = x0; x < w; ++x) {
        const int d = out[x];
        if (d == invalid) continue;
        const int lo = d >> 4, hi = (d + 15) >> 4;
        const auto off = [&](int dd) {
          const int xr = x - dd;
          return xr >= 0 && b.right_disp[xr] >= 0 &&
                 std::abs(b.right_disp[xr] - dd) > b.p.lr_max_diff;
        };
        if (off(lo) && off(hi)) out[x] = invalid;
      }
    }
  }
}

/// One function for the frame, so that its AVX2 clone holds every loop; the
/// bands StereoDepth uses (multiples of 16) with their size known to the compiler.
__attribute__((target_clones("avx2", "default"))) void sweep(RangeSgm::Buffers& b,
                                                             const cv::Mat& left,
                                                             const cv::Mat& right, cv::Mat& disp,
                                                             int y_first, int y_out, int y_end) {
  switch (b.p.num_d) {
    case 16:
      return sweep_band<16>(b, left, right, disp, y_first, y_out, y_end);
    case 32:
      return sweep_band<32>(b, left, right, disp, y_first, y_out, y_end);
    case 48:
      return sweep_band<48>(b, left, right, disp, y_first, y_out, y_end);
    case 64:
      return sweep_band<64>(b, left, right, disp, y_first, y_out, y_end);
    case 80:
      return sweep_band<80>(b, left, right, disp, y_first, y_out, y_end);
    case 96:
      return sweep_band<96>(b, left, right, disp, y_first, y_out, y_end);
    case 112:
      return sweep_band<112>(b, left, right, disp, y_first, y_out, y_end);
    case 128:
      return sweep_band<128>(b, left, right, disp, y_first, y_out, y_end);
    default:
      return sweep_band<0>(b, left, right, disp, y_first, y_out, y_end);
  }
}

}  // namespace

RangeSgm::RangeSgm(int width, int height, const RangeSgmParams& params) {
  if (width <= 0 || height <= 0 || params.num_d <= 0 || params.num_d > 256 || params.min_d < 0) {
    throw std::invalid_argument("RangeSgm: size must be positive, the band 1-256 disparities");
  }
  // A path's cost stays below max cost + p2; the three paths' sum must fit in 16 bits.
  if (params.p1 <= 0 || params.p2 < params.p1 ||
      3 * (2 * params.prefilter_cap + 64 + params.p2) > 0x7FFF || params.prefilter_cap < 1 ||
      params.prefilter_cap > 63 || params.uniqueness_percent < 0 ||
      params.uniqueness_percent > 99) {
    throw std::invalid_argument("RangeSgm: penalties, prefilter cap or uniqueness out of range");
  }
  Buffers b;
  b.w = width;
  b.h = height;
  b.p = params;
  b.slot = ((params.num_d + 2 * kPad + 15) / 16) * 16;
  const auto w = static_cast<std::size_t>(width), n = static_cast<std::size_t>(params.num_d);
  for (auto* v : {&b.tmp, &b.lf, &b.lf_min, &b.lf_max, &b.lraw, &b.lraw_min, &b.lraw_max})
    v->assign(w, 0);
  // The right rows are read up to the band past their end (costs that the
  // sweep then overwrites): padded with zeros.
  for (auto* v : {&b.rf, &b.rf_min, &b.rf_max, &b.rraw, &b.rraw_min, &b.rraw_max})
    v->assign(w + n + 1, 0);
  b.cost.assign(w * n, 0);
  b.sum.assign(w * n, 0);
  const std::size_t slots = w * static_cast<std::size_t>(b.slot);
  for (int i = 0; i < 2; ++i) {
    b.up[i].assign(slots, kSentinel);
    b.up_min[i].assign(w, 0);
  }
  b.right_cost.assign(w, 0);
  b.right_disp.assign(w, 0);
  b.along.assign(2 * static_cast<std::size_t>(b.slot), kSentinel);
  b.zero.assign(static_cast<std::size_t>(b.slot), kSentinel);
  std::fill_n(b.zero.begin() + kPad, params.num_d, I16{0});
  stripes_.assign(static_cast<std::size_t>(std::clamp(params.stripes, 1, std::max(1, height / 16))),
                  b);
}

void RangeSgm::compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& disp) {
  const int w = stripes_.front().w, h = stripes_.front().h;
  CV_Assert(left.type() == CV_8UC1 && right.type() == CV_8UC1 && left.cols == w && left.rows == h &&
            right.size() == left.size());
  disp.create(h, w, CV_16S);
  const int k = static_cast<int>(stripes_.size());
  cv::parallel_for_(cv::Range(0, k), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) {
      const int y_out = h * i / k, y_end = h * (i + 1) / k;
      sweep(stripes_[static_cast<std::size_t>(i)], left, right, disp,
            std::max(0, y_out - kStripeOverlap), y_out, y_end);
    }
  });
}

}  // namespace pbd::perception::detail
