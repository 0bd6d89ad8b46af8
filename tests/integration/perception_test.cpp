// Integration: the real pbd-perception process on the test's own DDS domain
// (PBD_DDS_DOMAIN from CTest). This test process is the other DDS peer: it
// publishes a session start with a rendered rig, rendered stereo frames of a
// scene (sim's renderer) and attention points, as pbd-devices and
// pbd-learning would, and reads the object reports, the heartbeat and the
// scene state perception publishes.

#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "pbd/api/model_json.hpp"
#include "pbd/api/scene.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"
#include "process.hpp"
#include "test_env.hpp"

namespace pbd::test {
namespace {

using namespace std::chrono_literals;
namespace dds = common::dds;
constexpr auto kGuard = 60s;  // hang guard only

struct Received {
  std::int32_t status = -1;
  std::string message;
  std::string object_json;
  std::vector<std::string> pictures;
};

class Peer {
 public:
  Peer()
      : p_(domain()),
        session_topic_(p_, common::kSessionTopic),
        stereo_topic_(p_, common::kStereoTopic),
        attention_topic_(p_, common::kAttentionTopic),
        report_topic_(p_, common::kObjectReportTopic),
        scene_topic_(p_, common::kSceneTopic),
        health_topic_(p_, common::kHealthTopic),
        session_(p_, session_topic_, dds::Qos::command()),
        stereo_(p_, stereo_topic_, dds::Qos::sensor_replay()),
        attention_(p_, attention_topic_, dds::Qos::command()),
        reports_(p_, report_topic_, dds::Qos::command()),
        scenes_(p_, scene_topic_, dds::Qos::state()),
        health_(p_, health_topic_, dds::Qos::state()) {}

  bool matched() const {
    return session_.matched_readers() > 0 && stereo_.matched_readers() > 0 &&
           attention_.matched_readers() > 0 && reports_.matched_writers() > 0;
  }

  void start(const std::string& session, const api::StereoRig& rig) {
    const std::string manifest =
        nlohmann::json{{"format", "pbd.bundle"}, {"calibration", api::to_json(rig)}}.dump();
    pbd_msgs_msg_dds__SessionEvent_ m{};
    m.session = const_cast<char*>(session.c_str());
    m.kind = const_cast<char*>("start");
    m.manifest_json = const_cast<char*>(manifest.c_str());
    m.message = const_cast<char*>("");
    session_.write(m);
  }

  void frame(const std::string& session, std::uint64_t seq, double t, const api::ImageRgb8& left,
             const api::ImageRgb8& right) {
    pbd_msgs_msg_dds__StereoFrame_ m{};
    common::fill_header(m.header, session, seq, t);
    m.width = static_cast<std::uint32_t>(left.width);
    m.height = static_cast<std::uint32_t>(left.height);
    m.encoding = const_cast<char*>("rgb8");
    m.left._buffer = const_cast<std::uint8_t*>(left.data.data());
    m.left._length = m.left._maximum = static_cast<std::uint32_t>(left.data.size());
    m.right._buffer = const_cast<std::uint8_t*>(right.data.data());
    m.right._length = m.right._maximum = static_cast<std::uint32_t>(right.data.size());
    stereo_.write(m);
  }

  void attention(const std::string& session, std::uint32_t index, double t,
                 const Eigen::Vector3d& p, const std::string& job_dir) {
    pbd_msgs_msg_dds__AttentionPointEvent_ m{};
    m.session = const_cast<char*>(session.c_str());
    m.index = index;
    m.action_index = static_cast<std::int32_t>(index);
    m.kind = const_cast<char*>("before_grasp");
    m.stamp_s = t;
    for (int i = 0; i < 3; ++i) m.position[i] = p[i];
    m.hand = 1;
    m.job_dir = const_cast<char*>(job_dir.c_str());
    attention_.write(m);
  }

  /// The report of (session, index), waiting for it (hang guard).
  std::optional<Received> report(const std::string& session, std::uint32_t index) {
    const std::string key = session + "#" + std::to_string(index);
    eventually(
        [&] {
          reports_.take_each(
              [&](const pbd_msgs_msg_dds__ObjectReport_& m, const dds_sample_info_t& info) {
                if (!info.valid_data) return;
                Received r{m.status, common::str(m.message), common::str(m.object_json), {}};
                for (std::uint32_t i = 0; i < m.pictures._length; ++i)
                  r.pictures.push_back(common::str(m.pictures._buffer[i]));
                got_[common::str(m.session) + "#" + std::to_string(m.index)] = r;
              });
          return got_.count(key) > 0;
        },
        kGuard);
    if (!got_.count(key)) return std::nullopt;
    return got_.at(key);
  }

  /// Forgets a received report (before asking again with the same index).
  void forget(const std::string& session, std::uint32_t index) {
    got_.erase(session + "#" + std::to_string(index));
  }

  /// The latest scene with at least `min_objects` objects (hang guard).
  std::optional<api::SceneDescription> scene(std::size_t min_objects) {
    std::optional<api::SceneDescription> s;
    eventually(
        [&] {
          scenes_.take_each(
              [&](const pbd_msgs_msg_dds__SceneState_& m, const dds_sample_info_t& info) {
                if (info.valid_data)
                  s = api::scene_from_json(nlohmann::json::parse(common::str(m.scene_json)));
              });
          return s && s->objects.size() >= min_objects;
        },
        kGuard);
    return s;
  }

  /// perception's last_error once it contains `text` (hang guard); empty if never.
  std::string health_error_containing(const std::string& text) {
    std::string last;
    eventually(
        [&] {
          health_.take_each(
              [&](const pbd_msgs_msg_dds__ServiceHealth_& m, const dds_sample_info_t& info) {
                if (!info.valid_data) return;
                const auto h = common::from_msg(m);
                if (h && h->service == "perception") last = h->last_error;
              });
          return last.find(text) != std::string::npos;
        },
        kGuard);
    return last.find(text) != std::string::npos ? last : std::string();
  }

 private:
  dds::Participant p_;
  dds::Topic<pbd_msgs_msg_dds__SessionEvent_> session_topic_;
  dds::Topic<pbd_msgs_msg_dds__StereoFrame_> stereo_topic_;
  dds::Topic<pbd_msgs_msg_dds__AttentionPointEvent_> attention_topic_;
  dds::Topic<pbd_msgs_msg_dds__ObjectReport_> report_topic_;
  dds::Topic<pbd_msgs_msg_dds__SceneState_> scene_topic_;
  dds::Topic<pbd_msgs_msg_dds__ServiceHealth_> health_topic_;
  dds::Writer<pbd_msgs_msg_dds__SessionEvent_> session_;
  dds::Writer<pbd_msgs_msg_dds__StereoFrame_> stereo_;
  dds::Writer<pbd_msgs_msg_dds__AttentionPointEvent_> attention_;
  dds::Reader<pbd_msgs_msg_dds__ObjectReport_> reports_;
  dds::Reader<pbd_msgs_msg_dds__SceneState_> scenes_;
  dds::Reader<pbd_msgs_msg_dds__ServiceHealth_> health_;
  std::map<std::string, Received> got_;
};

TEST(PerceptionService, AnswersAttentionPointsCountsBadFramesAndPublishesTheScene) {
  const auto dir = log_dir();
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto octomap = dir / "octomap.bt";
  const auto job_dir = dir / "job";
  Process perception("perception", {std::string(PBD_BIN_DIR) + "/pbd-perception"},
                     {{"PBD_PERCEPTION_OCTOMAP_PATH", octomap.string()},
                      {"PBD_PERCEPTION_SCENE_PERIOD_S", "0.3"},
                      {"PBD_PERCEPTION_RING_BUFFER_S", "10"}},
                     dir);
  Peer peer;
  ASSERT_TRUE(eventually([&] { return peer.matched(); }, kGuard)) << perception.err();

  // A held-out scene (not a training seed): pack, soda and dish apart.
  const auto rig = sim::head_stereo_rig(280, 200);
  const auto cat = api::load_object_catalog(api::default_object_catalog_path());
  const sim::StereoRenderer renderer(rig, cat);
  sim::Scene scene;
  const std::map<std::string, Eigen::Vector3d> placed = {
      {"pack", {-0.18, 0.12, 0}}, {"soda", {0.05, 0.02, 0}}, {"dish", {0.2, 0.2, 0}}};
  for (const auto& [name, pos] : placed) {
    sim::PlacedObject o;
    o.model = cat.index_of(name);
    o.pose.translation() = pos;
    scene.objects.push_back(o);
  }
  const Eigen::Vector3d soda = placed.at("soda");
  const double soda_top = cat.objects[cat.index_of("soda")].bounds().max().z();
  // Where the hand will close on the soda (the AP), and the hand on its way there.
  const double soda_radius = cat.objects[cat.index_of("soda")].footprint_radius();
  const Eigen::Vector3d hand = soda + Eigen::Vector3d(0, soda_radius + 0.02, 0.5 * soda_top);
  const Eigen::Vector3d approaching = hand + Eigen::Vector3d(0, 0.1, 0.08);
  sim::Scene with_hand = scene;
  with_hand.occluder =
      sim::Occluder{approaching, approaching + Eigen::Vector3d(0.05, 0.3, 0.15), 0.035};

  peer.start("s1", rig);
  ASSERT_TRUE(eventually(
      [&] { return perception.err().find("session s1 started") != std::string::npos; }, kGuard))
      << perception.err();
  std::uint64_t seq = 0;
  for (int k = 0; k < 8; ++k) {
    const auto f = renderer.render(k < 4 ? scene : with_hand, 9700 + static_cast<std::uint64_t>(k));
    peer.frame("s1", seq++, 0.1 * k, f.left, f.right);
  }
  // The attention point at t = 0.65 s: the frame of t = 0.6 s (the hand approaching the soda).
  peer.attention("s1", 0, 0.65, hand, job_dir.string());
  const auto r0 = peer.report("s1", 0);
  ASSERT_TRUE(r0) << perception.err();
  ASSERT_EQ(r0->status, 0) << r0->message;
  const auto model = api::object_model_from_json(nlohmann::json::parse(r0->object_json));
  EXPECT_EQ(model.label, "soda") << r0->message;
  EXPECT_EQ(model.shape_histogram.size(), cat.objects.size());
  EXPECT_GT(model.dimensions.z(), 0.08);
  EXPECT_GE(r0->pictures.size(), 5U);
  for (const auto& p : r0->pictures) {
    EXPECT_EQ(p.rfind("ap-0/", 0), 0U) << p;
    EXPECT_GT(std::filesystem::file_size(job_dir / p), 100U) << p;
  }

  // A frame of the wrong size is logged with its session and seq, counted, dropped.
  const api::ImageRgb8 small(100, 80, 3, 90);
  peer.frame("s1", seq++, 0.8, small, small);
  const auto f9 = renderer.render(with_hand, 9709);
  peer.frame("s1", seq++, 0.9, f9.left, f9.right);
  const std::string error = peer.health_error_containing("bad frames: 1");
  EXPECT_NE(error.find("session s1 seq 8"), std::string::npos) << error;
  EXPECT_NE(perception.err().find("bad frame: session s1 seq 8: size 100x80"), std::string::npos)
      << perception.err();
  // ... and the next attention point is answered (from the good frame at 0.9 s).
  peer.attention("s1", 1, 0.95, hand, "");
  const auto r1 = peer.report("s1", 1);
  ASSERT_TRUE(r1) << perception.err();
  EXPECT_EQ(r1->status, 0) << r1->message;
  EXPECT_TRUE(r1->pictures.empty()) << "no job_dir: no pictures";
  EXPECT_NE(r1->message.find("best of 3"), std::string::npos)
      << r1->message;  // perception.ap_frames: 0.9, 0.7, 0.6 s

  // An attention point of a session perception never saw: frames not available.
  peer.attention("nope", 7, 0.5, hand, "");
  const auto r2 = peer.report("nope", 7);
  ASSERT_TRUE(r2) << perception.err();
  EXPECT_EQ(r2->status, 2) << r2->message;
  // One before the first frame of a known session: not available either.
  peer.attention("s1", 2, -1.0, hand, "");
  const auto r3 = peer.report("s1", 2);
  ASSERT_TRUE(r3);
  EXPECT_EQ(r3->status, 2) << r3->message;

  // The scene state: the hand gone again, the three objects where they stand, and its octomap file.
  for (int k = 0; k < 4; ++k) {
    const auto f = renderer.render(scene, 9710 + static_cast<std::uint64_t>(k));
    peer.frame("s1", seq++, 1.0 + 0.4 * k, f.left, f.right);
  }
  const auto sc = peer.scene(3);
  ASSERT_TRUE(sc) << perception.err();
  for (const auto& [name, pos] : placed) {
    const auto it = std::find_if(
        sc->objects.begin(), sc->objects.end(),
        [&](const api::SceneObjectEntry& o) { return (o.position - pos).head<2>().norm() < 0.03; });
    ASSERT_NE(it, sc->objects.end()) << name << " in " << api::to_json(*sc).dump();
    EXPECT_EQ(it->label, name);
  }
  EXPECT_GT(sc->revision, 0U);
  EXPECT_EQ(sc->octomap_path, octomap.string());
  EXPECT_TRUE(std::filesystem::exists(octomap));

  // Frames are taken off the DDS thread while the worker analyses: a burst
  // of 400 frames (more than the 256 a sensor_replay reader queues) of a new
  // session goes through while an attention point of s1 (still buffered) is
  // analysed. The time is printed, not asserted.
  peer.start("burst", rig);
  ASSERT_TRUE(eventually(
      [&] { return perception.err().find("session burst started") != std::string::npos; }, kGuard));
  const auto fb = renderer.render(with_hand, 9720);
  peer.attention("s1", 3, 0.65, hand, "");
  const auto t0 = std::chrono::steady_clock::now();
  for (std::uint64_t k = 0; k < 400; ++k) peer.frame("burst", k, k / 30.0, fb.left, fb.right);
  const double burst_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "burst: 400 frames of 280x200 written in %.2f s (%.0f frames/s) while perception analysed an "
      "attention point\n",
      burst_s, 400 / burst_s);
  const auto rs = peer.report("s1", 3);
  ASSERT_TRUE(rs);
  EXPECT_EQ(rs->status, 0) << rs->message;
  // 400 frames at 30 Hz span 13.3 s: the first ones left the 10 s ring.
  ASSERT_TRUE(eventually(
      [&] {
        peer.forget("burst", 99);
        peer.attention("burst", 99, 13.3, hand,
                       "");  // a probe: answered once the burst's last frame is in
        const auto r = peer.report("burst", 99);
        return r && r->message.find("seq 399") != std::string::npos;
      },
      kGuard));
  peer.attention("burst", 0, 0.5, hand, "");
  const auto re = peer.report("burst", 0);
  ASSERT_TRUE(re);
  EXPECT_EQ(re->status, 2) << re->message;
  EXPECT_NE(re->message.find("evicted"), std::string::npos) << re->message;

  // Frames are pinned for their attention points: a session with a rig
  // perception has no object library for yet (its head 1 mm higher), so
  // the first AP's analysis starts by training one (seconds). Meanwhile the
  // second AP waits, and a burst overwrites its frames in the 10 s ring. It
  // is still analysed from them: they were copied out when they were known.
  api::StereoRig raised = rig;
  raised.table_from_left.translation().z() += 0.001;
  const sim::StereoRenderer raised_renderer(raised, cat);
  peer.start("pinned", raised);
  ASSERT_TRUE(eventually(
      [&] { return perception.err().find("session pinned started") != std::string::npos; },
      kGuard));
  for (int k = 0; k < 8; ++k) {
    const auto f =
        raised_renderer.render(k < 4 ? scene : with_hand, 9730 + static_cast<std::uint64_t>(k));
    peer.frame("pinned", static_cast<std::uint64_t>(k), 0.1 * k, f.left, f.right);
  }
  peer.attention("pinned", 0, 0.65, hand, "");
  peer.attention("pinned", 1, 0.65, hand, "");
  const auto fr = raised_renderer.render(with_hand, 9740);
  for (std::uint64_t k = 0; k < 400; ++k)
    peer.frame("pinned", 8 + k, 0.8 + k / 30.0, fr.left, fr.right);
  for (std::uint32_t i : {0U, 1U}) {
    const auto r = peer.report("pinned", i);
    ASSERT_TRUE(r) << perception.err();
    EXPECT_EQ(r->status, 0) << i << ": " << r->message;
    // One of the three frames before the AP (t = 0.4, 0.5, 0.6 s), none of the burst's.
    const bool pinned_frame = r->message.find("frame seq 4 at t = 0.400 s") != std::string::npos ||
                              r->message.find("frame seq 5 at t = 0.500 s") != std::string::npos ||
                              r->message.find("frame seq 6 at t = 0.600 s") != std::string::npos;
    EXPECT_TRUE(pinned_frame) << i << ": " << r->message;
  }
  EXPECT_NE(perception.err().find("object library for a 280x200 rig"), std::string::npos);

  perception.signal(SIGTERM);
  EXPECT_EQ(perception.wait(kGuard), 0) << perception.err();
}

}  // namespace
}  // namespace pbd::test
