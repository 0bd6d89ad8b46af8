// Optimised HMM forward and Viterbi (sparse predecessor lists, per-frame
// scaling) against the plain dense log-space references, in the same run.
// Prints reference time / optimised time per algorithm and model size.
//
//   build/tests/hmm_bench

#include <benchmark/benchmark.h>

#include "ratio_reporter.hpp"

#include <cstdio>
#include <random>
#include <string>

#include "pbd/learning/hmm/hmm.hpp"

namespace {

using namespace pbd::learning;

constexpr int kFrames = 300;  // 10 s of glove data at 30 Hz

// A left-right chain of `models` 5-state primitives (no skips), looped back
// to its start as a spotting network is: 5 * models states.
Transitions network(int models) {
  const int n = 5 * models;
  Transitions t = left_right(n, 0, 0.6);
  // Exit of each primitive may also return to the start (the loop).
  for (int m = 0; m < models; ++m) {
    const int last = 5 * m + 4;
    if (last + 1 < n) {
      t.a(last, last + 1) = 0.3;
      t.a(last, 0) += 0.1;
    } else {
      t.exit(last) = 0.3;
      t.a(last, 0) += 0.1;
    }
  }
  return t;
}

Eigen::MatrixXd log_b(int n) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(-40, 5);
  return Eigen::MatrixXd::NullaryExpr(kFrames, n, [&] { return g(rng); });
}

void BM_Forward(benchmark::State& state) {
  const Transitions t = network(static_cast<int>(state.range(0)));
  const TransitionGraph g(t);
  const Eigen::MatrixXd b = log_b(t.size());
  Workspace ws;
  for (auto _ : state) benchmark::DoNotOptimize(forward(g, b, ws));
}
void BM_ForwardReference(benchmark::State& state) {
  const Transitions t = network(static_cast<int>(state.range(0)));
  const Eigen::MatrixXd b = log_b(t.size());
  for (auto _ : state) benchmark::DoNotOptimize(reference::forward(t, b));
}
void BM_Viterbi(benchmark::State& state) {
  const Transitions t = network(static_cast<int>(state.range(0)));
  const TransitionGraph g(t);
  const Eigen::MatrixXd b = log_b(t.size());
  Workspace ws;
  for (auto _ : state) benchmark::DoNotOptimize(viterbi(g, b, ws));
}
void BM_ViterbiReference(benchmark::State& state) {
  const Transitions t = network(static_cast<int>(state.range(0)));
  const Eigen::MatrixXd b = log_b(t.size());
  for (auto _ : state) benchmark::DoNotOptimize(reference::viterbi(t, b));
}
// 1 primitive (5 states) and a 9-primitive network (45 states, Table 2's size).
BENCHMARK(BM_Forward)->Arg(1)->Arg(9);
BENCHMARK(BM_ForwardReference)->Arg(1)->Arg(9);
BENCHMARK(BM_Viterbi)->Arg(1)->Arg(9);
BENCHMARK(BM_ViterbiReference)->Arg(1)->Arg(9);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  pbd::bench::RatioReporter rec;
  benchmark::RunSpecifiedBenchmarks(&rec);
  benchmark::Shutdown();
  std::printf(
      "\nspeed-up of the optimised algorithms over the dense log-space references (%d frames):\n",
      kFrames);
  for (const char* algo : {"Forward", "Viterbi"}) {
    for (const char* n : {"1", "9"}) {
      const std::string fast = std::string("BM_") + algo + "/" + n;
      const std::string ref = std::string("BM_") + algo + "Reference/" + n;
      if (rec.time(fast) == 0 || rec.time(ref) == 0) continue;
      std::printf("  %-8s %2d states: ratio reference/optimised %.1f\n", algo, 5 * std::stoi(n),
                  rec.time(ref) / rec.time(fast));
    }
  }
  return 0;
}
