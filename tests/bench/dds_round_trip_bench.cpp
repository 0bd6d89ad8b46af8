// Request/reply round trip through pbd's DDS layer (Requester -> Replier in
// another process -> reply) against Cyclone's own ddsperf ping/pong on the
// same host, in the same run. Prints the ratio pbd / ddsperf of the mean
// round-trip time (goal: <= 1.2); see Baseline for what is compared.
//
//   build/tests/dds_round_trip_bench            # both, then the ratio
//   build/tests/dds_round_trip_bench --pong     # (internal) the replier process
//
// Domains: PBD_DDS_DOMAIN (default 150) for pbd, +1 for ddsperf, so that the
// two never share traffic. CYCLONEDDS_URI defaults to the loopback config.

#include <benchmark/benchmark.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "pbd/common/config.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"

extern char** environ;

namespace {

namespace dds = pbd::common::dds;
using PingReq = pbd_msgs_srv_dds__Ping_Request_;
using PingRep = pbd_msgs_srv_dds__Ping_Response_;
const std::string kService = "pbd/bench/ping";

std::uint32_t domain() {
  if (std::getenv("PBD_DDS_DOMAIN") == nullptr) setenv("PBD_DDS_DOMAIN", "150", 1);
  return static_cast<std::uint32_t>(
      pbd::common::Config::load(std::nullopt, pbd::common::process_env()).get_int("dds.domain"));
}

volatile sig_atomic_t g_stop = 0;

int run_pong() {
  signal(SIGTERM, [](int) { g_stop = 1; });
  dds::Participant p(domain());
  dds::Replier<PingReq, PingRep> replier(p, kService);
  // As every service answers ping (service.cpp).
  replier.serve_on_arrival([](const PingReq& rq, PingRep& rp) {
    rp.payload = rq.payload;
    rp.responder = const_cast<char*>("bench");
  });
  while (g_stop == 0) dds_sleepfor(DDS_MSECS(100));
  return replier.failed_replies() == 0 ? 0 : 1;
}

pid_t spawn(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawnp(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

void stop(pid_t pid) {
  if (pid <= 0) return;
  kill(pid, SIGTERM);
  int st = 0;
  waitpid(pid, &st, 0);
}

// ddsperf's figures, medians over its once-a-second reports (the first,
// with discovery and warm-up, left out), in microseconds:
//  - rtt_us: round trip. ddsperf's "mean" is half the round trip (its pong
//    handler records (now - ping timestamp) / 2, a one-way latency), so the
//    round trip is twice the printed figure.
//  - cycle_us: wall time of one whole ping -> pong -> next ping, from the
//    number of round trips ddsperf completed in each report interval; a
//    cross-check of rtt_us.
struct Baseline {
  double rtt_us = 0;
  double cycle_us = 0;
};

Baseline ddsperf_baseline(std::uint32_t d) {
  const std::string dom = std::to_string(d);
  const pid_t pong = spawn({"ddsperf", "-i", dom, "-D", "7", "pong"});
  if (pong < 0) {
    std::fprintf(stderr, "cannot start ddsperf (Debian package cyclonedds-tools)\n");
    return {};
  }
  const std::string cmd = "ddsperf -i " + dom + " -D 6 ping 2>&1";
  FILE* f = popen(cmd.c_str(), "r");
  std::vector<double> cycles;
  std::vector<double> reported;
  char line[1024];
  double t_prev = -1;
  // A latency line: "[pid] 2.000  host:pid size 12 mean 40.7us min ... cnt 12214".
  while (f != nullptr && std::fgets(line, sizeof line, f) != nullptr) {
    const char* close = std::strchr(line, ']');
    const char* mean = std::strstr(line, " mean ");
    const char* cnt_at = std::strstr(line, " cnt ");
    if (line[0] != '[' || close == nullptr || mean == nullptr || cnt_at == nullptr) continue;
    const double t = std::strtod(close + 1, nullptr);
    const double one_way_us = std::strtod(mean + 6, nullptr);
    const double cnt = std::strtod(cnt_at + 5, nullptr);
    if (t_prev >= 0 && cnt > 0) {
      cycles.push_back((t - t_prev) * 1e6 / cnt);
      reported.push_back(one_way_us);
    }
    t_prev = t;
  }
  if (f != nullptr) pclose(f);
  stop(pong);
  if (cycles.empty()) return {};
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  return {2 * median(reported), median(cycles)};
}

double g_pbd_total_s = 0;
std::int64_t g_pbd_calls = 0;

void BM_PbdRequestReply(benchmark::State& state) {
  dds::Participant p(domain());
  dds::Requester<PingReq, PingRep> client(p, kService);
  if (!client.wait_for_service(std::chrono::seconds(10))) {
    state.SkipWithError("no pong process matched");
    return;
  }
  PingReq rq{};
  for (int i = 0; i < 200; ++i) (void)client.call(rq, std::chrono::seconds(1));  // warm-up
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto r = client.call(rq, std::chrono::seconds(1));
    g_pbd_total_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++g_pbd_calls;
    if (!r.has_value()) {
      state.SkipWithError(r.error().message.c_str());
      return;
    }
  }
}
BENCHMARK(BM_PbdRequestReply)->UseRealTime()->MinTime(4.0)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  if (std::getenv("CYCLONEDDS_URI") == nullptr) setenv("CYCLONEDDS_URI", PBD_DDS_URI, 1);
  if (argc > 1 && std::strcmp(argv[1], "--pong") == 0) return run_pong();
  const std::uint32_t d = domain();

  const Baseline baseline = ddsperf_baseline(d + 1);

  char self[4096] = {};
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return 1;
  const pid_t pong = spawn({self, "--pong"});
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  stop(pong);

  if (g_pbd_calls == 0 || baseline.rtt_us <= 0) {
    std::printf("ratio: not measured (pbd calls %lld, ddsperf round trip %.1f us)\n",
                static_cast<long long>(g_pbd_calls), baseline.rtt_us);
    return 1;
  }
  const double pbd_us = g_pbd_total_s / static_cast<double>(g_pbd_calls) * 1e6;
  std::printf("\nround trip (mean, closed loop, two processes on loopback):\n");
  std::printf("  pbd Requester::call -> Replier:  %.1f us\n", pbd_us);
  std::printf(
      "  ddsperf ping/pong round trip:    %.1f us  (2 x its one-way figure; cycle %.1f us)\n",
      baseline.rtt_us, baseline.cycle_us);
  std::printf("ratio pbd/ddsperf: %.2f (goal <= 1.2)\n", pbd_us / baseline.rtt_us);
  return 0;
}
