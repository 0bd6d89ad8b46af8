// The CCH vote matrix (perception/colour_histograms.hpp): the incremental
// scanner (integral images; set_image + votes for one model) against the
// naive per-window count, on the same rendered 280x200 scene, palette, model
// and window in one run. Prints the ratio (goal <= 0.02).

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>

#include "pbd/perception/objects/colour_histograms.hpp"
#include "pbd/perception/scene/evaluation.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"
#include "ratio_reporter.hpp"

namespace {

using namespace pbd;

struct Data {
  sim::StereoFrame frame;
  std::vector<Eigen::Vector3d> palette;
  api::ColourCooccurrence model;
  Data() {
    const auto rig = sim::head_stereo_rig(280, 200);
    const auto cat = api::load_object_catalog(api::default_object_catalog_path());
    const sim::StereoRenderer renderer(rig, cat);
    frame = renderer.render(sim::sample_scene(cat, 1200), 1200);
    const api::ImageGray8 none;
    palette = perception::kmeans_palette({&frame.left}, {&none}, 10, 1);
    model = perception::region_cch(frame.left,
                                   perception::label_mask(frame.ids, sim::kFirstObjectId), palette);
  }
};

const Data& data() {
  static const Data d;
  return d;
}

const perception::ScanOptions kScan{24, 24, 4};

void BM_VotesIncremental(benchmark::State& state) {
  const auto& d = data();
  perception::CchScanner scanner(d.palette, 10.0, kScan);
  perception::VoteMatrix votes;
  for (auto _ : state) {
    scanner.set_image(d.frame.left);
    scanner.votes(d.model, votes);
    benchmark::DoNotOptimize(votes.votes.data());
  }
}
BENCHMARK(BM_VotesIncremental)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_VotesNaive(benchmark::State& state) {
  const auto& d = data();
  perception::CchScanner scanner(d.palette, 10.0, kScan);
  scanner.set_image(d.frame.left);  // (quantisation; the naive count is what is timed)
  perception::VoteMatrix votes;
  for (auto _ : state) {
    scanner.votes_naive(d.model, votes);
    benchmark::DoNotOptimize(votes.votes.data());
  }
}
BENCHMARK(BM_VotesNaive)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  pbd::bench::RatioReporter rec;
  benchmark::RunSpecifiedBenchmarks(&rec);
  benchmark::Shutdown();
  const double ours = rec.time("BM_VotesIncremental/real_time");
  const double base = rec.time("BM_VotesNaive/iterations:3/real_time");
  // Same votes from both (the test checks this too).
  const auto& d = data();
  perception::CchScanner scanner(d.palette, 10.0, kScan);
  scanner.set_image(d.frame.left);
  perception::VoteMatrix a, b;
  scanner.votes(d.model, a);
  scanner.votes_naive(d.model, b);
  double diff = 0;
  for (std::size_t i = 0; i < a.votes.size(); ++i)
    diff = std::max(diff, std::abs(a.votes[i] - b.votes[i]));
  std::printf(
      "\nCCH vote matrix, 280x200, 10 colours, d_max 10, window 24x24 step 4 (%dx%d cells):\n",
      a.cols, a.rows);
  if (ours > 0 && base > 0) {
    std::printf(
        "  incremental (set_image + votes) %.2f ms, naive per-window %.1f ms: ratio %.4f (goal <= "
        "0.02); max |vote difference| %.1e\n",
        ours, base, ours / base, diff);
  }
  return 0;
}
