// Streaming gesture spotting of both hands, in multiples of real time on one
// core (goal >= 2000x), against offline Viterbi over the same network and
// frames in the same run (printed as a ratio). The network is trained at
// start-up on simulated training subjects (a few seconds).
//
//   build/tests/spotter_bench

#include <benchmark/benchmark.h>

#include "ratio_reporter.hpp"

#include <cstdio>
#include <memory>

#include "pbd/learning/gestures/spotter.hpp"
#include "pbd/learning/gestures/spotter_training.hpp"
#include "pbd/sim/devices/glove.hpp"

namespace {

using namespace pbd;

constexpr double kSeconds = 60.0;  // of both hands per iteration

struct Fixture {
  std::unique_ptr<learning::GestureNetwork> net;
  std::array<std::vector<learning::GloveFeature>, 2> frames;
  std::array<std::vector<double>, 2> stamps;
};

Fixture& fixture() {
  static Fixture f = [] {
    Fixture x;
    const auto subjects = sim::make_glove_subjects(5, 11);
    sim::GloveSimulator simulator(12);
    std::vector<learning::SpotterUtterance> train;
    const auto add = [&](const sim::GloveRecording& rec, api::Hand hand) {
      std::vector<learning::LabelSpan> spans;
      for (const auto& s : rec.segments)
        if (s.hand == hand)
          spans.push_back({s.start_s, s.end_s, std::string(sim::to_string(s.primitive))});
      for (auto& u :
           learning::label_utterances(rec.samples[static_cast<std::size_t>(hand)], hand, spans))
        train.push_back(std::move(u));
    };
    for (int s = 0; s < 4; ++s) {
      for (int g = 0; g < api::kGestureCount; ++g)
        add(simulator.isolated(subjects[static_cast<std::size_t>(s)], static_cast<api::Gesture>(g)),
            api::Hand::kRight);
      const auto session = simulator.record(subjects[static_cast<std::size_t>(s)], 30);
      add(session, api::Hand::kLeft);
      add(session, api::Hand::kRight);
    }
    x.net = std::make_unique<learning::GestureNetwork>(
        learning::train_spotter_primitives(train, {.embedded_iterations = 3}));
    const auto held_out = simulator.record(subjects[4], kSeconds);
    for (int h = 0; h < 2; ++h)
      learning::glove_features(held_out.samples[static_cast<std::size_t>(h)],
                               static_cast<api::Hand>(h), x.frames[static_cast<std::size_t>(h)],
                               x.stamps[static_cast<std::size_t>(h)]);
    return x;
  }();
  return f;
}

void BM_StreamingTwoHands(benchmark::State& state) {
  Fixture& f = fixture();
  std::vector<learning::SpottedGesture> out;
  out.reserve(1024);
  for (auto _ : state) {
    out.clear();
    for (int h = 0; h < 2; ++h) {
      learning::StreamingSpotter s(*f.net, static_cast<api::Hand>(h));
      const auto& fr = f.frames[static_cast<std::size_t>(h)];
      const auto& st = f.stamps[static_cast<std::size_t>(h)];
      for (std::size_t t = 0; t < fr.size(); ++t) s.push(fr[t], st[t], out);
      s.finish(out);
    }
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["x_real_time"] = benchmark::Counter(
      kSeconds * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_OfflineViterbiTwoHands(benchmark::State& state) {
  Fixture& f = fixture();
  for (auto _ : state) {
    for (int h = 0; h < 2; ++h) {
      auto r = learning::spot_offline(*f.net, static_cast<api::Hand>(h),
                                      f.frames[static_cast<std::size_t>(h)],
                                      f.stamps[static_cast<std::size_t>(h)]);
      benchmark::DoNotOptimize(r.data());
    }
  }
  state.counters["x_real_time"] = benchmark::Counter(
      kSeconds * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_StreamingTwoHands)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_OfflineViterbiTwoHands)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  (void)fixture();  // train outside the timed runs
  pbd::bench::RatioReporter rec;
  benchmark::RunSpecifiedBenchmarks(&rec);
  benchmark::Shutdown();
  const double stream_ms = rec.time("BM_StreamingTwoHands/real_time");
  const double offline_ms = rec.time("BM_OfflineViterbiTwoHands/real_time");
  if (stream_ms > 0 && offline_ms > 0) {
    std::printf("\nstreaming spotting of two hands: %.0fx real time on one core (goal >= 2000x)\n",
                kSeconds * 1000 / stream_ms);
    std::printf("ratio offline Viterbi time / streaming time: %.2f\n", offline_ms / stream_ms);
  }
  return 0;
}
