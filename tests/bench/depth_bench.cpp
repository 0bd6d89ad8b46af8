// Depth pipeline (grey conversion, range-gated semi-global matching, left-right
// check, median, speckle filter, disparity -> depth -> organised colour cloud
// in the table frame) against OpenCV's StereoSGBM with default parameters
// (StereoSGBM::create(0, n): MODE_SGBM, block 3, every other parameter at its
// default; n raised to cover the range: 0..47 at 280x200, 0..111 at 640x480)
// in the same run, at both resolutions, with the accuracy of both on held-out
// rendered scenes. Goals: <= 0.5x the baseline's time at equal or better
// accuracy; >= 60 frames/s at 280x200.
//
// Threads: both run with OpenCV's default thread pool (one thread per core);
// the pipeline matches two stripes of rows on it, the default MODE_SGBM has
// no parallel code. The ratio that counts is BM_Paired's: each iteration
// times the pipeline and then the baseline on the same frame, so that both
// see the same load from other processes; the medians of the two are
// compared. The separate benchmarks give each one's rate.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "pbd/perception/scene/cloud.hpp"
#include "pbd/perception/scene/evaluation.hpp"
#include "pbd/perception/stereo/depth.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "ratio_reporter.hpp"

namespace {

using namespace pbd;

struct Data {
  api::StereoRig rig;
  std::vector<sim::StereoFrame> frames;
};

const Data& data(int w, int h) {
  static std::map<int, Data> cache;
  auto it = cache.find(w);
  if (it != cache.end()) return it->second;
  Data d;
  d.rig = sim::head_stereo_rig(w, h);
  const auto cat = api::load_object_catalog(api::default_object_catalog_path());
  const sim::StereoRenderer r(d.rig, cat);
  for (std::uint64_t seed = 1000; seed < 1008; ++seed)
    d.frames.push_back(r.render(sim::sample_scene(cat, seed), seed));
  return cache.emplace(w, std::move(d)).first->second;
}

int baseline_disparities(const api::StereoRig& rig) {
  return ((static_cast<int>(std::ceil(rig.disparity_at(0.51))) + 2 + 15) / 16) * 16;
}

/// The baseline's work on one frame: grey conversion and StereoSGBM::compute.
void baseline_frame(cv::StereoSGBM& sgbm, const sim::StereoFrame& f, cv::Mat& gl, cv::Mat& gr,
                    cv::Mat& disp) {
  const cv::Mat l(f.left.height, f.left.width, CV_8UC3,
                  const_cast<std::uint8_t*>(f.left.data.data()));
  const cv::Mat r(f.right.height, f.right.width, CV_8UC3,
                  const_cast<std::uint8_t*>(f.right.data.data()));
  cv::cvtColor(l, gl, cv::COLOR_RGB2GRAY);
  cv::cvtColor(r, gr, cv::COLOR_RGB2GRAY);
  sgbm.compute(gl, gr, disp);
}

struct Paired {
  double ours_ms = 0, base_ms = 0;
};
std::map<int, Paired> paired;  // by width

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

void BM_Paired(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0));
  const Data& d = data(w, static_cast<int>(state.range(1)));
  perception::StereoDepth sd(d.rig);
  perception::DepthFrame out;
  perception::PointCloud cloud;
  auto sgbm = cv::StereoSGBM::create(0, baseline_disparities(d.rig));
  cv::Mat gl, gr, disp;
  std::vector<double> ours, base;
  std::size_t i = 0;
  using Clock = std::chrono::steady_clock;
  for (auto _ : state) {
    const auto& f = d.frames[i++ % d.frames.size()];
    const auto t0 = Clock::now();
    sd.compute(f.left, f.right, out);
    perception::depth_to_cloud(out.depth, f.left, d.rig, cloud);
    const auto t1 = Clock::now();
    baseline_frame(*sgbm, f, gl, gr, disp);
    const auto t2 = Clock::now();
    benchmark::DoNotOptimize(cloud.valid_count());
    benchmark::DoNotOptimize(disp.data);
    ours.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    base.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
  }
  Paired p{median(ours), median(base)};
  paired[w] = p;
  state.counters["ours_ms"] = p.ours_ms;
  state.counters["opencv_ms"] = p.base_ms;
  state.counters["ratio"] = p.ours_ms / p.base_ms;
}

void BM_DepthPipeline(benchmark::State& state) {
  const Data& d = data(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  perception::StereoDepth sd(d.rig);
  perception::DepthFrame out;
  perception::PointCloud cloud;
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& f = d.frames[i++ % d.frames.size()];
    sd.compute(f.left, f.right, out);
    perception::depth_to_cloud(out.depth, f.left, d.rig, cloud);
    benchmark::DoNotOptimize(cloud.valid_count());
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_OpenCvDefaultSgbm(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0)), h = static_cast<int>(state.range(1));
  const Data& d = data(w, h);
  auto sgbm = cv::StereoSGBM::create(0, baseline_disparities(d.rig));
  cv::Mat gl, gr, disp;
  std::size_t i = 0;
  for (auto _ : state) {
    baseline_frame(*sgbm, d.frames[i++ % d.frames.size()], gl, gr, disp);
    benchmark::DoNotOptimize(disp.data);
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_Paired)
    ->Args({280, 200})
    ->Args({640, 480})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);
BENCHMARK(BM_DepthPipeline)
    ->Args({280, 200})
    ->Args({640, 480})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_OpenCvDefaultSgbm)
    ->Args({280, 200})
    ->Args({640, 480})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

perception::DepthScore accuracy(int w, int h, perception::Matcher m) {
  const Data& d = data(w, h);
  perception::DepthOptions o;
  o.matcher = m;  // the pipeline's default options otherwise
  perception::StereoDepth sd(d.rig, o);
  perception::DepthScore s;
  for (const auto& f : d.frames)
    s += perception::score_depth(sd.compute(f.left, f.right), f.depth, d.rig, 0.51, 1.01);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  pbd::bench::RatioReporter rec;
  benchmark::RunSpecifiedBenchmarks(&rec);
  benchmark::Shutdown();
  std::printf(
      "\ndepth pipeline vs OpenCV StereoSGBM defaults (8 held-out scenes, seeds 1000-1007; OpenCV "
      "threads: %d):\n",
      cv::getNumThreads());
  for (const auto& [w, h] : {std::pair{280, 200}, std::pair{640, 480}}) {
    char ours_name[64], base_name[64];  // (snprintf: GCC 12 warns falsely on std::string + here)
    std::snprintf(ours_name, sizeof ours_name, "BM_DepthPipeline/%d/%d/real_time", w, h);
    std::snprintf(base_name, sizeof base_name, "BM_OpenCvDefaultSgbm/%d/%d/real_time", w, h);
    const double ours = rec.time(ours_name), base = rec.time(base_name);
    const auto it = paired.find(w);
    if (it == paired.end() && (ours <= 0 || base <= 0)) continue;
    std::printf("  %dx%d:", w, h);
    if (it != paired.end()) {
      const Paired& p = it->second;
      std::printf(
          " paired: pipeline %.2f ms (%.0f frames/s%s), OpenCV default %.2f ms: ratio %.2f (goal "
          "<= 0.5)\n",
          p.ours_ms, 1000 / p.ours_ms, w == 280 ? ", goal >= 60" : "", p.base_ms,
          p.ours_ms / p.base_ms);
    }
    if (ours > 0 && base > 0) {
      std::printf(
          "           separate runs: pipeline %.2f ms, OpenCV default %.2f ms: ratio %.2f\n", ours,
          base, ours / base);
    }
    const auto a = accuracy(w, h, pbd::perception::DepthOptions{}.matcher);
    const auto b = accuracy(w, h, pbd::perception::Matcher::kOpenCvDefault);
    std::printf(
        "           bad pixels > 2 px %.2f %% vs %.2f %%, mean |depth error| %.2f vs %.2f mm, "
        "density %.1f %% vs %.1f %%\n",
        100 * a.bad_rate(), 100 * b.bad_rate(), a.mean_abs_error_mm(), b.mean_abs_error_mm(),
        100 * a.density(), 100 * b.density());
  }
  return 0;
}
