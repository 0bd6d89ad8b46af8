// pbd-devices' playback as fast as possible (rate 0) with a reader
// attached, against a baseline in the same process: the same messages
// written by plain DDS writers from memory (frames decoded beforehand), so
// the ratio is the cost of the player itself (PNG decoding, merging, pacing
// checks). Also PNG decoding alone. Reader and writers are two participants
// of this process on the loopback configuration.
//
// Also validate_bundle() (the gateway's check of an upload), cheap and with
// full decoding.
//
//   build/tests/devices_playback_bench [PBD_DDS_DOMAIN=228] [bundle dir, default data/bundles/pour]

#include <benchmark/benchmark.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include "pbd/common/msgs.hpp"
#include "player.hpp"
#include "ratio_reporter.hpp"
#include "sensor_readers.hpp"

namespace {

using namespace pbd;
namespace dds = common::dds;

std::string g_bundle = std::string(PBD_DATA_DIR) + "/bundles/pour";

std::uint32_t domain() {
  const char* d = std::getenv("PBD_DDS_DOMAIN");
  return d != nullptr ? static_cast<std::uint32_t>(std::atoi(d)) : 228u;
}

// Takes everything on the sensor and session topics on its own thread.
class Sink {
 public:
  explicit Sink(const dds::Participant& p)
      : r_(p), cg_(r_.glove), ct_(r_.tracker), cs_(r_.stereo), ce_(r_.session), ws_(p), guard_(p) {
    ws_.attach(cg_, 1);
    ws_.attach(ct_, 2);
    ws_.attach(cs_, 3);
    ws_.attach(ce_, 4);
    ws_.attach(guard_, 5);
    thread_ = std::thread([this] { run(); });
  }
  ~Sink() {
    stop_ = true;
    guard_.trigger();
    thread_.join();
  }
  std::atomic<std::uint64_t> samples{0};
  std::atomic<std::uint64_t> frames{0};
  std::atomic<std::uint64_t> ends{0};
  std::atomic<std::uint64_t> bytes{0};

  bool matched(std::uint32_t writers) const { return r_.matched(writers); }

 private:
  void run() {
    while (!stop_) {
      ws_.wait(std::chrono::milliseconds(100));
      guard_.take();
      r_.glove.take_each([&](const auto&, const auto& i) { samples += i.valid_data; });
      r_.tracker.take_each([&](const auto&, const auto& i) { samples += i.valid_data; });
      r_.stereo.take_each([&](const pbd_msgs_msg_dds__StereoFrame_& m, const auto& i) {
        if (!i.valid_data) return;
        bytes += m.left._length + m.right._length;
        ++frames;
        ++samples;
      });
      r_.session.take_each([&](const pbd_msgs_msg_dds__SessionEvent_& m, const auto& i) {
        if (i.valid_data && std::string(m.kind) == "end") ++ends;
      });
    }
  }
  test::SensorReaders r_;
  dds::ReadCondition cg_, ct_, cs_, ce_;
  dds::WaitSet ws_;
  dds::GuardCondition guard_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

struct World {
  dds::Participant writer_side{domain()};
  dds::Participant reader_side{domain()};
  Sink sink{reader_side};
  devices::Player player{
      writer_side, 4,
      std::make_shared<spdlog::logger>("bench", std::make_shared<spdlog::sinks::null_sink_mt>())};
  bundle::BundleReader bundle{g_bundle};
};

World& world() {
  static World w;
  return w;
}

void wait_for(const std::atomic<std::uint64_t>& v, std::uint64_t at_least) {
  while (v.load() < at_least) std::this_thread::sleep_for(std::chrono::microseconds(50));
}

std::size_t bundle_samples(const bundle::BundleReader& b) {
  const auto& m = b.manifest();
  return m.glove_samples[0] + m.glove_samples[1] + m.tracker_samples[0] + m.tracker_samples[1] +
         m.frames;
}

void set_counters(benchmark::State& state, std::size_t samples, std::size_t frames) {
  state.counters["samples/s"] = benchmark::Counter(static_cast<double>(samples),
                                                   benchmark::Counter::kIsIterationInvariantRate);
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames),
                                                  benchmark::Counter::kIsIterationInvariantRate);
}

// The player: open the bundle, merge, decode each PNG, write; the sink takes it all.
void BM_PlayerRate0(benchmark::State& state) {
  World& w = world();
  while (!w.sink.matched(1)) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const std::size_t n = bundle_samples(w.bundle);
  int k = 0;
  for (auto _ : state) {
    const std::uint64_t target = w.sink.samples.load() + n;
    const std::uint64_t ends = w.sink.ends.load() + 1;
    devices::Playback p{"bench-" + std::to_string(k++), g_bundle, 0.0,
                        devices::open_source(g_bundle)};
    if (w.player.enqueue(std::move(p)) < 0) state.SkipWithError("queue full");
    wait_for(w.sink.samples, target);
    wait_for(w.sink.ends, ends);
  }
  set_counters(state, n, w.bundle.frame_count());
}

// Baseline: the same messages from memory with plain writers.
void BM_RawWritesFromMemory(benchmark::State& state) {
  World& w = world();
  const auto& b = w.bundle;
  dds::Topic<pbd_msgs_msg_dds__GloveSample_> gt(w.writer_side, common::kGloveTopic);
  dds::Topic<pbd_msgs_msg_dds__TrackerSample_> tt(w.writer_side, common::kTrackerTopic);
  dds::Topic<pbd_msgs_msg_dds__StereoFrame_> st(w.writer_side, common::kStereoTopic);
  dds::Writer<pbd_msgs_msg_dds__GloveSample_> gw(w.writer_side, gt, dds::Qos::sensor_replay());
  dds::Writer<pbd_msgs_msg_dds__TrackerSample_> tw(w.writer_side, tt, dds::Qos::sensor_replay());
  dds::Writer<pbd_msgs_msg_dds__StereoFrame_> sw(w.writer_side, st, dds::Qos::sensor_replay());
  while (!w.sink.matched(2)) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::vector<api::ImageRgb8> lefts(b.frame_count()), rights(b.frame_count());
  for (std::size_t i = 0; i < b.frame_count(); ++i) b.read_frame(i, lefts[i], rights[i]);
  std::vector<double> stamps;
  for (std::size_t i = 0; i < b.frame_count(); ++i) stamps.push_back(b.frame_stamp(i));
  const auto order = bundle::playback_order(b.streams(), stamps);
  const std::string session = "raw";
  const std::size_t n = order.size();
  char enc[] = "rgb8";
  for (auto _ : state) {
    const std::uint64_t target = w.sink.samples.load() + n;
    std::uint64_t seq = 0;
    pbd_msgs_msg_dds__GloveSample_ g{};
    pbd_msgs_msg_dds__TrackerSample_ t{};
    pbd_msgs_msg_dds__StereoFrame_ s{};
    for (const auto& it : order) {
      switch (it.kind) {
        case bundle::PlaybackKind::kGlove:
          common::to_msg(b.streams().glove[static_cast<std::size_t>(it.hand)][it.index], it.hand,
                         g);
          common::fill_header(g.header, session, seq++, it.stamp_s);
          gw.write(g);
          break;
        case bundle::PlaybackKind::kTracker:
          common::to_msg((*b.streams().tracker)[static_cast<std::size_t>(it.hand)][it.index],
                         it.hand, t);
          common::fill_header(t.header, session, seq++, it.stamp_s);
          tw.write(t);
          break;
        case bundle::PlaybackKind::kStereo: {
          auto& l = lefts[it.index];
          auto& r = rights[it.index];
          common::fill_header(s.header, session, seq++, it.stamp_s);
          s.width = static_cast<std::uint32_t>(l.width);
          s.height = static_cast<std::uint32_t>(l.height);
          s.encoding = enc;
          s.left = {static_cast<std::uint32_t>(l.data.size()),
                    static_cast<std::uint32_t>(l.data.size()), l.data.data(), false};
          s.right = {static_cast<std::uint32_t>(r.data.size()),
                     static_cast<std::uint32_t>(r.data.size()), r.data.data(), false};
          sw.write(s);
          break;
        }
      }
    }
    wait_for(w.sink.samples, target);
  }
  set_counters(state, n, b.frame_count());
}

// PNG decoding alone (BundleReader::read_frame into reused images).
void BM_DecodeFrames(benchmark::State& state) {
  const bundle::BundleReader b(g_bundle);
  api::ImageRgb8 l, r;
  for (auto _ : state) {
    for (std::size_t i = 0; i < b.frame_count(); ++i) b.read_frame(i, l, r);
    benchmark::DoNotOptimize(l.data.data());
  }
  set_counters(state, b.frame_count(), b.frame_count());
}

// What the gateway runs on an upload: validate_bundle() (headers only) and with full decoding.
void BM_ValidateBundle(benchmark::State& state) {
  for (auto _ : state)
    benchmark::DoNotOptimize(bundle::validate_bundle(g_bundle, state.range(0) != 0).frames);
}

BENCHMARK(BM_ValidateBundle)->Arg(0)->Arg(1)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PlayerRate0)->UseRealTime()->MinTime(3.0)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RawWritesFromMemory)->UseRealTime()->MinTime(3.0)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DecodeFrames)->UseRealTime()->MinTime(2.0)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  if (std::getenv("CYCLONEDDS_URI") == nullptr) setenv("CYCLONEDDS_URI", PBD_DDS_URI, 1);
  benchmark::Initialize(&argc, argv);
  if (argc > 1) g_bundle = argv[1];
  pbd::bench::RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  const double player = reporter.time("BM_PlayerRate0/min_time:3.000/real_time");
  const double raw = reporter.time("BM_RawWritesFromMemory/min_time:3.000/real_time");
  const World& w = world();
  const double n = static_cast<double>(bundle_samples(w.bundle));
  const double frames = static_cast<double>(w.bundle.frame_count());
  if (player > 0 && raw > 0) {
    std::printf("\n%s: %.0f samples (%.0f stereo pairs of %dx%d) per playback\n", g_bundle.c_str(),
                n, frames, w.bundle.manifest().devices.image_width,
                w.bundle.manifest().devices.image_height);
    std::printf(
        "player, rate 0, reader attached: %.1f ms per playback = %.0f samples/s, %.0f pairs/s\n",
        player, n / player * 1e3, frames / player * 1e3);
    std::printf(
        "plain DDS writes from memory:    %.1f ms per playback = %.0f samples/s, %.0f pairs/s\n",
        raw, n / raw * 1e3, frames / raw * 1e3);
    std::printf(
        "ratio player/plain writes (time): %.2f; real time of the recording: %.1f s (%.0fx "
        "faster)\n",
        player / raw, w.bundle.manifest().duration_s,
        w.bundle.manifest().duration_s * 1e3 / player);
  }
  benchmark::Shutdown();
  return 0;
}
