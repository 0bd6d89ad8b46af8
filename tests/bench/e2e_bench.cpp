// Issue 9's end-to-end speed: from a bundle upload to the stored model, for
// a 60 s two-hand demonstration (the pour done eight times in a row by a
// held-out glove subject, stereo at 3 fps), through the five real services
// on the loopback DDS configuration and the gateway's HTTP API, as fast as
// the services go (rate 0). Goal: at most 5 s on this machine.
//
// Baseline, in the same run: reading the same bundle in-process (the
// streams, and every stereo pair decoded), the floor any upload-to-model
// path pays before it learns anything. The ratio is the whole pipeline's
// time over that floor.
//
//   build/tests/e2e_bench   (starts and stops the services itself)

#include "pbd/bundle/bundle.hpp"
#include "pbd/sim/demonstration/demonstration.hpp"
#include "pbd/sim/devices/task_script.hpp"

#include <benchmark/benchmark.h>
#include <httplib.h>
#include <signal.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <thread>

#include <nlohmann/json.hpp>

#include "process.hpp"
#include "ratio_reporter.hpp"

namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
const std::string kToken = "e2e-bench-token-0123456789abcdef";
const std::vector<std::string> kServices = {"perception", "learning", "motion", "devices",
                                            "gateway"};

struct World {
  fs::path dir;
  fs::path bundle, tar;
  double duration_s = 0;
  std::size_t frames = 0;
  int port = 0;
  std::map<std::string, std::unique_ptr<pbd::test::Process>> procs;

  World() {
    dir = fs::temp_directory_path() / ("pbd-e2e-bench-" + std::to_string(getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir / "jobs");
    // Eight pours in a row: a little over a minute of two-hand work.
    std::mt19937_64 rng(903);
    const auto subject = pbd::sim::make_glove_subjects(4, 901)[0];
    pbd::sim::GloveSimulator simulator(902);
    const auto rec =
        pbd::sim::perform(simulator, subject, pbd::sim::repeated(pbd::sim::pour_script(rng), 8));
    pbd::sim::DemonstrationRenderOptions options;
    options.fps = 3;
    bundle = dir / "pour-x8";
    const auto manifest =
        pbd::sim::write_demonstration_bundle(bundle, rec, "pour x8, seed 901", "pour", options);
    duration_s = manifest.duration_s;
    frames = manifest.frames;
    tar = dir / "pour-x8.tar";
    pbd::bundle::write_bundle_tar(bundle, tar);
    std::ofstream(dir / "tokens") << kToken << " read,submit\n";
    port = pbd::test::free_port();
    const std::map<std::string, std::string> env = {
        {"PBD_STORE_URL", "sqlite:" + (dir / "models.db").string()},
        {"PBD_JOBS_DIR", (dir / "jobs").string()},
        {"PBD_GATEWAY_LISTEN_PORT", std::to_string(port)},
        {"PBD_GATEWAY_TOKEN_FILE", (dir / "tokens").string()},
        {"PBD_PERCEPTION_OCTOMAP_PATH", (dir / "octomap.bt").string()},
    };
    for (const auto& s : kServices) {
      procs.emplace(s, std::make_unique<pbd::test::Process>(
                           s, std::vector<std::string>{std::string(PBD_BIN_DIR) + "/pbd-" + s}, env,
                           dir / "logs"));
    }
    httplib::Client cli("127.0.0.1", port);
    const bool up = pbd::test::eventually(
        [&] {
          auto r = cli.Get("/v1/health");
          return r && r->status == 200 && nlohmann::json::parse(r->body).at("status") == "ok";
        },
        60s);
    if (!up)
      throw std::runtime_error("the services did not come up; logs in " + (dir / "logs").string());
  }
  ~World() {
    for (auto& [n, p] : procs) p->signal(SIGTERM);
    for (auto& [n, p] : procs) p->wait(30s);
    fs::remove_all(dir);
  }
};

World& world() {
  static World w;
  return w;
}

// Upload, then poll the job until its model is stored.
void BM_UploadToStoredModel(benchmark::State& state) {
  World& w = world();
  std::ifstream in(w.tar, std::ios::binary);
  const std::string body((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  httplib::Client cli("127.0.0.1", w.port);
  cli.set_read_timeout(60, 0);
  const httplib::Headers auth = {{"Authorization", "Bearer " + kToken}};
  for (auto _ : state) {
    const auto res = cli.Post("/v1/demonstrations?rate=0", auth, body, "application/x-tar");
    if (!res || res->status != 202) {
      state.SkipWithError(
          ("upload failed: " + (res ? res->body : std::string("no answer"))).c_str());
      return;
    }
    const std::string id = nlohmann::json::parse(res->body).at("id");
    std::string st;
    while (st != "succeeded" && st != "failed") {
      std::this_thread::sleep_for(10ms);
      const auto j = cli.Get("/v1/jobs/" + id, auth);
      if (j && j->status == 200) st = nlohmann::json::parse(j->body).at("state");
    }
    const auto job = cli.Get("/v1/jobs/" + id, auth);
    if (st == "failed" || !job) {
      state.SkipWithError(
          ("the job failed: " + (job ? job->body : std::string("no answer"))).c_str());
      return;
    }
    // Every attention point had its frames (none overwritten in the ring
    // before it was analysed): fast playback must lose nothing.
    const auto detail = nlohmann::json::parse(job->body).at("detail");
    for (const auto& [index, note] : detail.at("attention_point_notes").items()) {
      if (note.get<std::string>().find("frames not available") != std::string::npos) {
        state.SkipWithError(("attention point " + index + ": " + note.get<std::string>()).c_str());
        return;
      }
    }
    state.counters["attention_points"] = detail.at("attention_points").get<double>();
    state.counters["recognised"] = detail.at("recognised").get<double>();
  }
}

// The floor: the bundle's streams read and every stereo pair decoded, in this process.
void BM_ReadBundleInProcess(benchmark::State& state) {
  World& w = world();
  pbd::api::ImageRgb8 left, right;
  for (auto _ : state) {
    const pbd::bundle::BundleReader reader(w.bundle);
    for (std::size_t i = 0; i < reader.frame_count(); ++i) reader.read_frame(i, left, right);
    benchmark::DoNotOptimize(left.data.data());
  }
}

BENCHMARK(BM_UploadToStoredModel)->UseRealTime()->Iterations(3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadBundleInProcess)->UseRealTime()->Iterations(3)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  if (std::getenv("CYCLONEDDS_URI") == nullptr) setenv("CYCLONEDDS_URI", PBD_DDS_URI, 1);
  if (std::getenv("PBD_DDS_DOMAIN") == nullptr) setenv("PBD_DDS_DOMAIN", "231", 1);
  benchmark::Initialize(&argc, argv);
  pbd::bench::RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  const double pipeline = reporter.time("BM_UploadToStoredModel/iterations:3/real_time");
  const double floor = reporter.time("BM_ReadBundleInProcess/iterations:3/real_time");
  if (pipeline > 0 && floor > 0) {
    const World& w = world();
    std::printf(
        "\n%.1f s two-hand demonstration (%zu stereo pairs, %.1f MB tar): upload to stored model "
        "%.2f s "
        "(goal <= 5 s: %s); reading it in-process %.2f s; ratio %.2f\n",
        w.duration_s, w.frames, static_cast<double>(fs::file_size(w.tar)) / 1e6, pipeline / 1e3,
        pipeline <= 5000 ? "met" : "not met", floor / 1e3, pipeline / floor);
  }
  benchmark::Shutdown();
  return 0;
}
