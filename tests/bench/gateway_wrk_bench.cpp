// GET /v1/models/{id} requests per second of the real pbd-gateway, measured
// with wrk (Debian's package), against a cpp-httplib hello-world server
// started in the same run with the same worker threads, keep-alive and
// TCP_NODELAY settings; prints each round and the median ratio (goal >= 0.8).
//
//   build/tests/gateway_wrk_bench [--seconds S] [--rounds N] [--connections C]
//                                 [--store sqlite|postgresql]
//
// Not a Google Benchmark program: the load comes from wrk, an external
// process, against servers on 127.0.0.1 only; every run is bounded (rounds
// x seconds). The gateway serves a real store holding one model of 6 hand
// actions (latest version fetched each request): SQLite by default, or with
// --store postgresql a PostgreSQL server started for the run on 127.0.0.1
// (tests/support/postgres_server.hpp), as the containers deploy it, with bearer tokens
// on and its default logging (level info: a successful read is a debug
// line, not written; every request is counted in its metrics). Both servers
// get the same request (wrk sends the Authorization header to both); the
// answers differ in size (5 bytes of "hello" against the model's 2.9 kB of
// JSON), printed at the start. The order of the two within a round
// alternates, so that neither is always the one measured first.

// Eigen (through pbd headers) before httplib: <resolv.h>'s `_res` macro breaks Eigen.
#include "pbd/api/model_json.hpp"
#include "pbd/store/model_store.hpp"

#include <httplib.h>
#include <signal.h>

#include <unistd.h>
#include <algorithm>
#include <array>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <iterator>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "postgres_server.hpp"
#include "process.hpp"
#include "sample_models.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr int kThreads = 16;        // gateway.threads default
constexpr int kKeepAliveMax = 100;  // the gateway's keep-alive request count
const std::string kToken = "bench-token-0123456789abcdef";

/// CPU time (user + system) of process `pid`, s; of this process for 0.
double cpu_seconds(pid_t pid) {
  std::ifstream in(pid == 0 ? std::string("/proc/self/stat")
                            : "/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::istringstream rest(text.substr(text.rfind(')') + 2));  // after "pid (comm) "
  std::vector<std::string> f((std::istream_iterator<std::string>(rest)),
                             std::istream_iterator<std::string>());
  if (f.size() < 13) return 0;
  return (std::stod(f[11]) + std::stod(f[12])) /
         static_cast<double>(sysconf(_SC_CLK_TCK));  // utime, stime
}

/// One wrk run: requests per second and the server's CPU microseconds per request.
struct Load {
  double rate = 0;
  double cpu_us = 0;
};

/// Runs wrk against `url`; returns requests per second (0 if wrk failed)
/// and, in `requests`, how many were answered.
double wrk(const std::string& url, int seconds, int connections, double& requests) {
  const std::string cmd = "wrk -t2 -c" + std::to_string(connections) + " -d" +
                          std::to_string(seconds) + "s -H 'Authorization: Bearer " + kToken + "' " +
                          url + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return 0;
  std::string out;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), p) != nullptr) out += buf.data();
  const int rc = pclose(p);
  std::smatch m;
  static const std::regex kRate(R"(Requests/sec:\s+([0-9.]+))");
  if (rc != 0 || !std::regex_search(out, m, kRate)) {
    std::cerr << "wrk failed (" << rc << "):\n" << out;
    return 0;
  }
  if (out.find("Non-2xx") != std::string::npos) {
    std::cerr << "wrk saw error answers:\n" << out;
    return 0;
  }
  static const std::regex kCount(R"(([0-9]+) requests in)");
  std::smatch c;
  requests = std::regex_search(out, c, kCount) ? std::stod(c[1].str()) : 0;
  if (requests == 0) std::cerr << "wrk got no answer in " << seconds << " s:\n" << out;
  return std::stod(m[1].str());
}

/// wrk against `url` with the server's CPU time measured around it.
Load measure(const std::string& url, int seconds, int connections, pid_t server) {
  const double cpu0 = cpu_seconds(server);
  double requests = 0;
  Load l;
  l.rate = wrk(url, seconds, connections, requests);
  const double cpu1 = cpu_seconds(server);
  l.cpu_us = requests > 0 ? (cpu1 - cpu0) * 1e6 / requests : 0;
  return l;
}

}  // namespace

int main(int argc, char** argv) {
  std::signal(SIGPIPE, SIG_IGN);  // wrk closes connections the hello server writes to
  int seconds = 1;
  int rounds = 15;
  int connections = 8;
  std::string store_kind = "sqlite";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--seconds") seconds = std::stoi(argv[i + 1]);
    if (a == "--rounds") rounds = std::stoi(argv[i + 1]);
    if (a == "--connections") connections = std::stoi(argv[i + 1]);
    if (a == "--store") store_kind = argv[i + 1];
  }
  if (store_kind != "sqlite" && store_kind != "postgresql") {
    std::cerr << "gateway_wrk_bench: --store is sqlite or postgresql, not '" << store_kind << "'\n";
    return 2;
  }
  // The gateway's DDS side on loopback and a domain of its own (not the
  // default 0 that services started by hand join), so that no other pbd
  // process on this host sends it heartbeats or job states to handle while
  // it is measured; the hello-world server has no DDS side at all.
  if (std::getenv("CYCLONEDDS_URI") == nullptr) setenv("CYCLONEDDS_URI", PBD_DDS_URI, 1);
  if (std::getenv("PBD_DDS_DOMAIN") == nullptr) setenv("PBD_DDS_DOMAIN", "230", 1);
  if (std::system("command -v wrk >/dev/null 2>&1") != 0) {
    std::cerr
        << "gateway_wrk_bench: wrk not found; install Debian's wrk (deploy/debian-packages.txt)\n";
    return 2;
  }
  std::string tmpl = (fs::temp_directory_path() / "pbd-wrk-XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) return 2;
  const fs::path dir = tmpl;
  std::unique_ptr<pbd::test::PostgresServer> postgres;
  std::string store_url = "sqlite:" + (dir / "models.db").string();
  if (store_kind == "postgresql") {
    const auto bin = pbd::test::postgres_bin_dir();
    if (bin.empty()) {
      std::cerr
          << "gateway_wrk_bench: no PostgreSQL server binaries (Debian's postgresql package)\n";
      return 2;
    }
    postgres = std::make_unique<pbd::test::PostgresServer>(bin);
    store_url = "postgresql:" + postgres->create_database();
  }
  {
    auto store = pbd::store::open_store(store_url);
    if (!store->put(pbd::test::sample_model(1, 3, "bench-model"))) return 2;
  }
  std::ofstream(dir / "tokens") << kToken << " read\n";

  // The baseline: hello world, same library, threads and keep-alive.
  httplib::Server hello;
  hello.new_task_queue = [] { return new httplib::ThreadPool(kThreads); };
  hello.set_keep_alive_max_count(kKeepAliveMax);
  hello.set_tcp_nodelay(true);  // as the gateway
  hello.Get("/hello", [](const httplib::Request&, httplib::Response& res) {
    res.set_content("hello", "text/plain");
  });
  const int hello_port = hello.bind_to_any_port("127.0.0.1");
  std::thread hello_thread([&] { hello.listen_after_bind(); });

  const int gw_port = pbd::test::free_port();
  pbd::test::Process gw("gateway", {std::string(PBD_BIN_DIR) + "/pbd-gateway"},
                        {{"PBD_GATEWAY_LISTEN_PORT", std::to_string(gw_port)},
                         {"PBD_GATEWAY_TOKEN_FILE", (dir / "tokens").string()},
                         {"PBD_GATEWAY_THREADS", std::to_string(kThreads)},
                         {"PBD_STORE_URL", store_url},
                         {"PBD_JOBS_DIR", (dir / "jobs").string()}},
                        dir / "logs");
  httplib::Client probe("127.0.0.1", gw_port);
  const bool up = pbd::test::eventually(
      [&] {
        auto r = probe.Get("/v1/models/bench-model", {{"Authorization", "Bearer " + kToken}});
        return r && r->status == 200;
      },
      30s);
  if (!up) {
    std::cerr << "gateway did not serve the model:\n" << gw.err();
    hello.stop();
    hello_thread.join();
    return 2;
  }

  const std::string hello_url = "http://127.0.0.1:" + std::to_string(hello_port) + "/hello";
  const std::string gw_url =
      "http://127.0.0.1:" + std::to_string(gw_port) + "/v1/models/bench-model";
  std::vector<double> ratios;
  std::vector<double> cpu_ratios;
  std::printf(
      "wrk -t2 -c%d -d%ds, %d server threads, keep-alive max %d requests, gateway on DDS domain "
      "%s, store %s\n",
      connections, seconds, kThreads, kKeepAliveMax, std::getenv("PBD_DDS_DOMAIN"),
      store_kind.c_str());
  {
    httplib::Client hello_probe("127.0.0.1", hello_port);
    const auto h = hello_probe.Get("/hello", {{"Authorization", "Bearer " + kToken}});
    const auto g = probe.Get("/v1/models/bench-model", {{"Authorization", "Bearer " + kToken}});
    std::printf("answer bodies: hello-world %zu bytes, GET /v1/models/{id} %zu bytes\n",
                h ? h->body.size() : 0, g ? g->body.size() : 0);
  }
  for (int r = 0; r < rounds; ++r) {
    // The hello server runs in this process (whose main thread waits for
    // wrk meanwhile), the gateway in its own.
    Load base;
    Load gate;
    if (r % 2 == 0) {
      base = measure(hello_url, seconds, connections, 0);
      gate = measure(gw_url, seconds, connections, gw.pid());
    } else {
      gate = measure(gw_url, seconds, connections, gw.pid());
      base = measure(hello_url, seconds, connections, 0);
    }
    const double ratio = base.rate > 0 ? gate.rate / base.rate : 0;
    ratios.push_back(ratio);
    cpu_ratios.push_back(gate.cpu_us > 0 ? base.cpu_us / gate.cpu_us : 0);
    std::printf(
        "round %d: hello-world %.0f req/s (%.1f us CPU each), GET /v1/models/{id} %.0f req/s (%.1f "
        "us), ratio %.3f\n",
        r + 1, base.rate, base.cpu_us, gate.rate, gate.cpu_us, ratio);
    std::fflush(stdout);
  }
  std::sort(ratios.begin(), ratios.end());
  std::sort(cpu_ratios.begin(), cpu_ratios.end());
  const double median = ratios[ratios.size() / 2];
  std::printf(
      "gateway GET /v1/models/{id} / httplib hello-world: median ratio %.3f (goal >= 0.8)\n",
      median);
  std::printf(
      "server CPU per request, hello-world / gateway: median %.3f (less sensitive to other load)\n",
      cpu_ratios[cpu_ratios.size() / 2]);

  gw.signal(SIGTERM);
  (void)gw.wait(30s);
  hello.stop();
  hello_thread.join();
  std::error_code ec;
  fs::remove_all(dir, ec);
  return median > 0 ? 0 : 1;
}
