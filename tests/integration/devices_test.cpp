// Integration: the real pbd-devices process on the test's DDS domain. This
// test is a DDS peer: it requests pbd/devices/play and reads the session,
// glove, tracker and stereo topics as pbd-learning and pbd-perception do.

#include <signal.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "pbd/bundle/bundle.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"
#include "process.hpp"
#include "sample_bundle.hpp"
#include "sensor_readers.hpp"
#include "test_env.hpp"

namespace pbd::test {
namespace {

using namespace std::chrono_literals;
namespace dds = common::dds;
namespace fs = std::filesystem;
constexpr auto kGuard = 60s;  // hang guard only

fs::path log_dir() {
  return fs::path(PBD_TEST_LOG_DIR) /
         ::testing::UnitTest::GetInstance()->current_test_info()->name();
}

fs::path work_dir(const std::string& name) {
  const fs::path d = fs::path(PBD_TEST_LOG_DIR) / "bundles" / name;
  fs::remove_all(d);
  return d;
}

// A small bundle: both gloves at 30 Hz, a tracker at 15 Hz, 5 pairs at 3 fps
// of 40x30 noise images, over 1.5 s.
fs::path write_bundle(const std::string& name) {
  const fs::path d = work_dir(name);
  write_sample_bundle(d, 5, 40, 30, 45, 22);
  return d;
}

// One received sample of any sensor topic.
struct Got {
  char topic;  // 'g', 't', 's'
  std::string session;
  std::uint64_t seq;
  double device_stamp_s;
  std::int64_t written_ns;  // header.stamp
  int hand;
  double first_value;  // glove joint 0 / tracker ref x / first left pixel
};

std::int64_t ns(const builtin_interfaces_msg_dds__Time_& t) {
  return std::int64_t{t.sec} * 1'000'000'000 + t.nanosec;
}

struct SessionEv {
  std::string session, kind, manifest, message;
  std::uint64_t samples;
};

// The test's DDS peer.
class Peer {
 public:
  Peer() : participant_(domain()), r_(participant_), play_(participant_, common::kPlayService) {}

  bool wait_matched() {
    return play_.wait_for_service(kGuard) && eventually([&] { return r_.matched(); }, kGuard);
  }

  struct Reply {
    int status = -1;
    std::string message, field;
  };
  Reply play(const std::string& session, const std::string& source, double rate) {
    pbd_msgs_srv_dds__Play_Request_ req{};
    req.session = const_cast<char*>(session.c_str());
    req.source = const_cast<char*>(source.c_str());
    req.rate = rate;
    auto r = play_.call(req, 30s);
    if (!r) return {-1, r.error().message, ""};
    return {r.value()->status, common::str(r.value()->message), common::str(r.value()->field)};
  }

  // Takes whatever arrived.
  void poll() {
    r_.glove.take_each([&](const pbd_msgs_msg_dds__GloveSample_& m, const dds_sample_info_t& i) {
      if (i.valid_data)
        got_.push_back({'g', common::str(m.header.session), m.header.seq, m.header.device_stamp_s,
                        ns(m.header.stamp), m.hand, m.joints[0]});
    });
    r_.tracker.take_each([&](const pbd_msgs_msg_dds__TrackerSample_& m,
                             const dds_sample_info_t& i) {
      if (i.valid_data)
        got_.push_back({'t', common::str(m.header.session), m.header.seq, m.header.device_stamp_s,
                        ns(m.header.stamp), m.hand, m.reference_position[0]});
    });
    r_.stereo.take_each([&](const pbd_msgs_msg_dds__StereoFrame_& m, const dds_sample_info_t& i) {
      if (!i.valid_data) return;
      EXPECT_EQ(m.left._length, m.width * m.height * 3);
      EXPECT_EQ(m.right._length, m.width * m.height * 3);
      EXPECT_EQ(common::str(m.encoding), "rgb8");
      got_.push_back({'s', common::str(m.header.session), m.header.seq, m.header.device_stamp_s,
                      ns(m.header.stamp), 0,
                      m.left._length > 0 ? static_cast<double>(m.left._buffer[0]) : -1.0});
    });
    r_.session.take_each([&](const pbd_msgs_msg_dds__SessionEvent_& m, const dds_sample_info_t& i) {
      if (i.valid_data)
        events_.push_back({common::str(m.session), common::str(m.kind),
                           common::str(m.manifest_json), common::str(m.message), m.samples});
    });
  }

  std::vector<Got> samples(const std::string& session) const {
    std::vector<Got> out;
    for (const auto& g : got_) {
      if (g.session == session) out.push_back(g);
    }
    return out;
  }
  std::vector<SessionEv> events(const std::string& session) const {
    std::vector<SessionEv> out;
    for (const auto& e : events_) {
      if (e.session == session) out.push_back(e);
    }
    return out;
  }
  const std::vector<SessionEv>& all_events() const { return events_; }
  const std::vector<Got>& all_samples() const { return got_; }

  // Polls until `session` has an "end" or "aborted" event and `samples`
  // samples arrived (or the guard).
  bool wait_done(const std::string& session, std::size_t samples) {
    return eventually(
        [&] {
          poll();
          const auto ev = events(session);
          const bool done = std::any_of(ev.begin(), ev.end(), [](const SessionEv& e) {
            return e.kind == "end" || e.kind == "aborted";
          });
          return done && this->samples(session).size() >= samples;
        },
        kGuard);
  }

 private:
  dds::Participant participant_;
  SensorReaders
      r_;  // before play_, as pbd-learning's (job_runner.cpp): no first sample lost to discovery
  dds::Requester<pbd_msgs_srv_dds__Play_Request_, pbd_msgs_srv_dds__Play_Response_> play_;
  std::vector<Got> got_;
  std::vector<SessionEv> events_;
};

Process start_devices(const std::string& tag) {
  return Process("devices-" + tag, {std::string(PBD_BIN_DIR) + "/pbd-devices"},
                 {{"PBD_LOG_FORMAT", "json"}}, log_dir());
}

TEST(DevicesTest, PlaysABundleInDeviceTimeOrderAndRefusesABadOne) {
  const fs::path good = write_bundle("good");
  const bundle::BundleReader bundle(good);
  const auto& mf = bundle.manifest();
  const std::size_t n_glove = mf.glove_samples[0] + mf.glove_samples[1];
  const std::size_t n_tracker = mf.tracker_samples[0] + mf.tracker_samples[1];
  const std::size_t total = n_glove + n_tracker + mf.frames;

  Process devices = start_devices("main");
  Peer peer;
  ASSERT_TRUE(peer.wait_matched()) << devices.err();

  // A bad bundle: status 1 naming the problem, nothing published.
  const fs::path bad = write_bundle("bad");
  {
    std::string m;
    std::ifstream in(bad / "manifest.json");
    std::ostringstream ss;
    ss << in.rdbuf();
    m = ss.str();
    m.replace(m.find("\"format_version\": 1"), 19, "\"format_version\": 7");
    std::ofstream(bad / "manifest.json", std::ios::trunc) << m;
  }
  const auto r_bad = peer.play("bad-1", bad.string(), 0);
  EXPECT_EQ(r_bad.status, 1);
  EXPECT_NE(r_bad.message.find("manifest.json: format_version 7 is not supported (1)"),
            std::string::npos)
      << r_bad.message;
  EXPECT_EQ(r_bad.field, "source:manifest.json:format_version");
  const auto r_missing = peer.play("bad-2", (good / "nope").string(), 0);
  EXPECT_EQ(r_missing.status, 1);
  EXPECT_EQ(r_missing.field, "source");
  const auto r_rate = peer.play("bad-3", good.string(), -1);
  EXPECT_EQ(r_rate.status, 1);
  EXPECT_EQ(r_rate.field, "rate");

  // The service stays up and plays the good one, as fast as we take it.
  const auto r = peer.play("job-1", good.string(), 0);
  ASSERT_EQ(r.status, 0) << r.message;
  ASSERT_TRUE(peer.wait_done("job-1", total)) << devices.err();
  // A second play of the same bundle, at 4x real time.
  const auto r2 = peer.play("job-2", good.string(), 4);
  ASSERT_EQ(r2.status, 0) << r2.message;
  ASSERT_TRUE(peer.wait_done("job-2", total)) << devices.err();

  for (const std::string session : {"job-1", "job-2"}) {
    SCOPED_TRACE(session);
    const auto ev = peer.events(session);
    ASSERT_EQ(ev.size(), 2u);
    EXPECT_EQ(ev[0].kind, "start");
    EXPECT_EQ(ev[0].manifest, mf.json) << "start carries the bundle's manifest";
    EXPECT_EQ(ev[1].kind, "end") << ev[1].message;
    EXPECT_EQ(ev[1].samples, total);
    auto got = peer.samples(session);
    ASSERT_EQ(got.size(), total);
    // Counts per topic and hand, seq from 0 without gaps, stamps and contents as in the bundle.
    std::map<char, std::vector<Got>> by;
    for (const auto& g : got) by[g.topic].push_back(g);
    ASSERT_EQ(by['g'].size(), n_glove);
    ASSERT_EQ(by['t'].size(), n_tracker);
    ASSERT_EQ(by['s'].size(), mf.frames);
    for (auto& [topic, v] : by) {
      std::sort(v.begin(), v.end(), [](const Got& a, const Got& b) { return a.seq < b.seq; });
      for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(v[i].seq, i) << topic;
    }
    std::array<std::size_t, 2> gi{}, ti{};
    for (const auto& g : by['g']) {
      const auto& s =
          bundle.streams()
              .glove[static_cast<std::size_t>(g.hand)][gi[static_cast<std::size_t>(g.hand)]++];
      EXPECT_EQ(g.device_stamp_s, s.stamp_s);
      EXPECT_EQ(g.first_value, s.joints[0]);
    }
    for (const auto& t : by['t']) {
      const auto& s = (*bundle.streams().tracker)[static_cast<std::size_t>(t.hand)]
                                                 [ti[static_cast<std::size_t>(t.hand)]++];
      EXPECT_EQ(t.device_stamp_s, s.stamp_s);
      EXPECT_EQ(t.first_value, s.reference_position[0]);
    }
    api::ImageRgb8 left, right;
    for (const auto& s : by['s']) {
      bundle.read_frame(s.seq, left, right);
      EXPECT_EQ(s.device_stamp_s, bundle.frame_stamp(s.seq));
      EXPECT_EQ(s.first_value, left.data[0]);
    }
    // Device-time order over all topics: written one after another by one
    // thread, so a sample written later never has an earlier device stamp.
    std::sort(got.begin(), got.end(), [](const Got& a, const Got& b) {
      return a.written_ns != b.written_ns ? a.written_ns < b.written_ns
                                          : a.device_stamp_s < b.device_stamp_s;
    });
    for (std::size_t i = 1; i < got.size(); ++i) {
      EXPECT_LE(got[i - 1].device_stamp_s, got[i].device_stamp_s)
          << "sample " << i << " written out of device-time order";
    }
  }
  // Nothing was ever published for the refused requests.
  for (const auto& e : peer.all_events())
    EXPECT_EQ(e.session.rfind("bad-", 0), std::string::npos) << e.session;
  for (const auto& g : peer.all_samples())
    EXPECT_EQ(g.session.rfind("bad-", 0), std::string::npos) << g.session;

  devices.signal(SIGTERM);
  EXPECT_EQ(devices.wait(kGuard), 0) << devices.err();
}

TEST(DevicesTest, QueuedPlaybacksRunOneAfterAnother) {
  const fs::path good = write_bundle("queue");
  Process devices = start_devices("queue");
  Peer peer;
  ASSERT_TRUE(peer.wait_matched()) << devices.err();
  const auto a = peer.play("q-a", good.string(), 0.5);  // about 3 s
  const auto b = peer.play("q-b", good.string(), 0);
  ASSERT_EQ(a.status, 0) << a.message;
  ASSERT_EQ(b.status, 0) << b.message;
  EXPECT_EQ(b.message, "playback queued behind 1");
  ASSERT_TRUE(peer.wait_done("q-b", 1)) << devices.err();
  ASSERT_TRUE(peer.wait_done("q-a", 1)) << devices.err();
  std::vector<std::string> order;
  for (const auto& e : peer.all_events()) order.push_back(e.kind + " " + e.session);
  EXPECT_EQ(order, (std::vector<std::string>{"start q-a", "end q-a", "start q-b", "end q-b"}));
  devices.signal(SIGTERM);
  EXPECT_EQ(devices.wait(kGuard), 0) << devices.err();
}

TEST(DevicesTest, FrameGoneBadMidwayAbortsAndTheServiceKeepsPlaying) {
  const fs::path d = write_bundle("bad_frame");
  {
    std::ifstream in(d / "frames/left/000003.png", std::ios::binary);
    std::string png((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(d / "frames/left/000003.png", std::ios::binary | std::ios::trunc)
        << png.substr(0, png.size() / 2);
  }
  Process devices = start_devices("bad_frame");
  Peer peer;
  ASSERT_TRUE(peer.wait_matched()) << devices.err();
  const auto r = peer.play("cut", d.string(), 0);
  ASSERT_EQ(r.status, 0) << "the cheap checks pass: the cut shows only when the frame is decoded";
  ASSERT_TRUE(peer.wait_done("cut", 1)) << devices.err();
  auto ev = peer.events("cut");
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].kind, "start");
  EXPECT_EQ(ev[1].kind, "aborted");
  EXPECT_EQ(ev[1].message.rfind("frames/left/000003.png: truncated or corrupt PNG", 0), 0u)
      << ev[1].message;
  // Frames 0-2 (and the samples before frame 3's stamp) went out first.
  EXPECT_TRUE(eventually(
      [&] {
        peer.poll();
        return peer.samples("cut").size() >= ev[1].samples;
      },
      kGuard));
  const auto got = peer.samples("cut");
  EXPECT_EQ(got.size(), ev[1].samples);
  EXPECT_EQ(std::count_if(got.begin(), got.end(), [](const Got& g) { return g.topic == 's'; }), 3);
  for (const auto& g : got) EXPECT_LT(g.device_stamp_s, 1.0 + 1e-9);
  // Still serving.
  const fs::path good = write_bundle("after_bad_frame");
  ASSERT_EQ(peer.play("after", good.string(), 0).status, 0);
  ASSERT_TRUE(peer.wait_done("after", 1)) << devices.err();
  EXPECT_EQ(peer.events("after").back().kind, "end");
  devices.signal(SIGTERM);
  EXPECT_EQ(devices.wait(kGuard), 0) << devices.err();
}

TEST(DevicesTest, LiveSimulationAndSigtermMidPlaybackAborts) {
  Process devices = start_devices("sigterm");
  Peer peer;
  ASSERT_TRUE(peer.wait_matched()) << devices.err();
  const auto bad = peer.play("sim-bad", "sim:juggle:3", 1);
  EXPECT_EQ(bad.status, 1);
  EXPECT_EQ(bad.field, "source");
  // The live pour plays in real time (about 10 s); stop the service after a few frames.
  const auto r = peer.play("live", "sim:pour:5", 1);
  ASSERT_EQ(r.status, 0) << r.message;
  ASSERT_TRUE(eventually(
      [&] {
        peer.poll();
        const auto s = peer.samples("live");
        return std::count_if(s.begin(), s.end(), [](const Got& g) { return g.topic == 's'; }) >= 3;
      },
      kGuard))
      << devices.err();
  const auto ev0 = peer.events("live");
  ASSERT_FALSE(ev0.empty());
  EXPECT_EQ(ev0[0].kind, "start");
  EXPECT_NE(ev0[0].manifest.find("\"calibration\""), std::string::npos);
  EXPECT_NE(ev0[0].manifest.find("\"world_to_table\""), std::string::npos);
  devices.signal(SIGTERM);
  ASSERT_TRUE(peer.wait_done("live", 1)) << devices.err();
  const auto ev = peer.events("live");
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[1].kind, "aborted");
  EXPECT_EQ(ev[1].message, "pbd-devices stopping");
  // "aborted" counts what was written: exactly what arrives.
  EXPECT_TRUE(eventually(
      [&] {
        peer.poll();
        return peer.samples("live").size() >= ev[1].samples;
      },
      kGuard));
  EXPECT_EQ(peer.samples("live").size(), ev[1].samples);
  EXPECT_GT(ev[1].samples, 0u);
  EXPECT_EQ(devices.wait(kGuard), 0) << devices.err();
}

}  // namespace
}  // namespace pbd::test
