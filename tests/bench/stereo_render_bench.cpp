// Stereo scene renderer: frames per second (a frame = left and right colour
// images with noise, ground-truth depth and labels) at 280x200 and 640x480,
// against the plain ray caster (every solid against every ray) in the same
// run. Goal: >= 30 frames/s at 280x200 (a live stream).

#include <benchmark/benchmark.h>

#include <cstdio>

#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"
#include "ratio_reporter.hpp"

namespace {

using namespace pbd;

void render(benchmark::State& state, bool screen_bounds) {
  const int w = static_cast<int>(state.range(0)), h = static_cast<int>(state.range(1));
  const auto cat = api::load_object_catalog(api::default_object_catalog_path());
  sim::RenderOptions opt;
  opt.screen_bounds = screen_bounds;
  const sim::StereoRenderer r(sim::head_stereo_rig(w, h), cat, opt);
  sim::SceneSamplerOptions so;
  so.min_objects = so.max_objects = 6;
  so.occluder_probability = 1.0;
  const sim::Scene scene = sim::sample_scene(cat, 42, so);
  sim::StereoFrame f;
  std::uint64_t seed = 0;
  for (auto _ : state) {
    r.render(scene, ++seed, f);
    benchmark::DoNotOptimize(f.left.data.data());
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_Render(benchmark::State& state) { render(state, true); }
void BM_RenderPlain(benchmark::State& state) { render(state, false); }

BENCHMARK(BM_Render)
    ->Args({280, 200})
    ->Args({640, 480})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_RenderPlain)
    ->Args({280, 200})
    ->Args({640, 480})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  pbd::bench::RatioReporter rec;
  benchmark::RunSpecifiedBenchmarks(&rec);
  benchmark::Shutdown();
  std::printf(
      "\nstereo renderer (6 objects and a hand and arm; left + right colour, depth, labels):\n");
  for (const char* size : {"280/200", "640/480"}) {
    const double fast = rec.time(std::string("BM_Render/") + size + "/real_time"),
                 plain = rec.time(std::string("BM_RenderPlain/") + size + "/real_time");
    if (fast <= 0) continue;
    std::printf("  %s: %.0f frames/s%s", size, 1000.0 / fast,
                std::string(size) == "280/200" ? " (goal: >= 30)" : "");
    if (plain > 0)
      std::printf(", %.1fx the plain ray caster's %.0f frames/s", plain / fast, 1000.0 / plain);
    std::printf("\n");
  }
  return 0;
}
