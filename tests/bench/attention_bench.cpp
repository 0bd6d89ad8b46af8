// Cost of the detailed analysis at one attention point (depth, table
// removal, nearest region, hue + CCH + shape histograms over 8 templates,
// recognition, vote matrix) against the geometric half alone (depth + table
// removal, StereoPipeline without the map) on the same held-out frames, and
// of one scene-tracker update (the same plus the octomap and a template
// match per recognised object). Prints the ratios.

#include <benchmark/benchmark.h>

#include <cstdio>
#include <memory>

#include "object_library.hpp"
#include "pbd/perception/attention/attention.hpp"
#include "pbd/perception/scene/pipeline.hpp"
#include "pbd/perception/tracking/scene_tracker.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"
#include "ratio_reporter.hpp"

namespace {

using namespace pbd;

struct Frame {
  sim::StereoFrame f;
  Eigen::Vector3d ap;
};

struct Data {
  api::StereoRig rig = sim::head_stereo_rig(280, 200);
  api::ObjectCatalog cat = api::load_object_catalog(api::default_object_catalog_path());
  std::vector<Frame> frames;
  std::unique_ptr<perception::AttentionAnalyser> analyser;
  std::unique_ptr<perception::SceneTracker> tracker;
  std::unique_ptr<perception::StereoPipeline> pipeline;
  Data() {
    const sim::StereoRenderer renderer(rig, cat);
    sim::SceneSamplerOptions so;
    so.occluder_probability = 0;
    for (std::uint64_t seed = 9800; seed < 9808; ++seed) {
      const auto scene = sim::sample_scene(cat, seed, so);
      const auto& o = scene.objects[seed % scene.objects.size()];
      const auto& t = cat.objects[o.model];
      const Eigen::Vector3d ap =
          o.pose.translation() + Eigen::Vector3d(0, std::min(t.footprint_radius(), 0.05) + 0.02,
                                                 0.5 * t.bounds().max().z());
      frames.push_back({renderer.render(scene, seed), ap});
    }
    const auto lib = perception_service::render_object_library(rig, cat);
    analyser = std::make_unique<perception::AttentionAnalyser>(rig, cat, lib);
    tracker = std::make_unique<perception::SceneTracker>(rig, cat, lib);
    perception::PipelineOptions po;
    po.update_map = false;
    pipeline = std::make_unique<perception::StereoPipeline>(rig, po);
  }
};

Data& data() {
  static Data d;
  return d;
}

void BM_DepthAndTable(benchmark::State& state) {
  auto& d = data();
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& f = d.frames[i++ % d.frames.size()].f;
    auto r = d.pipeline->process(f.left, f.right);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_DepthAndTable)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_AttentionAnalysis(benchmark::State& state) {
  auto& d = data();
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& f = d.frames[i++ % d.frames.size()];
    auto r = d.analyser->analyse(f.f.left, f.f.right, f.ap);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_AttentionAnalysis)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SceneUpdate(benchmark::State& state) {
  auto& d = data();
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& f = d.frames[i % d.frames.size()].f;
    auto r = d.tracker->update(f.left, f.right, static_cast<double>(i++));
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_SceneUpdate)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  pbd::bench::RatioReporter rec;
  benchmark::RunSpecifiedBenchmarks(&rec);
  benchmark::Shutdown();
  const double base = rec.time("BM_DepthAndTable/real_time"),
               ap = rec.time("BM_AttentionAnalysis/real_time"),
               scene = rec.time("BM_SceneUpdate/real_time");
  std::printf("\n280x200, 8 held-out frames (seeds 9800-9807):\n");
  if (base > 0 && ap > 0)
    std::printf(
        "  attention-point analysis %.1f ms = %.2f x depth + table removal alone (%.1f ms)\n", ap,
        ap / base, base);
  if (base > 0 && scene > 0)
    std::printf("  scene-tracker update %.1f ms = %.2f x depth + table removal alone\n", scene,
                scene / base);
  return 0;
}
