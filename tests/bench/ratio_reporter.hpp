#pragma once

// A console reporter that also keeps each benchmark's real time per
// iteration, so that a benchmark program can print ratios between runs of
// the same process.

#include <benchmark/benchmark.h>

#include <map>
#include <string>

namespace pbd::bench {

class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs) {
      if (r.iterations > 0) times_[r.benchmark_name()] = r.GetAdjustedRealTime();
    }
    ConsoleReporter::ReportRuns(runs);
  }
  /// Real time per iteration of `name` (in the benchmark's unit); 0 if it did not run.
  [[nodiscard]] double time(const std::string& name) const {
    auto it = times_.find(name);
    return it == times_.end() ? 0.0 : it->second;
  }

 private:
  std::map<std::string, double> times_;
};

}  // namespace pbd::bench
