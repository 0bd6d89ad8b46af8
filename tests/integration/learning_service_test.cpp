// Integration: the real pbd-learning process on a private DDS domain. The
// test process is the DDS peer of the services pbd-learning talks to: it
// answers pbd/devices/play and then plays a simulated pour on the sensor
// topics as pbd-devices does (its own player is tested in its own test),
// and answers the attention points on rt/pbd/perception/objects as
// pbd-perception does, from the simulator's truth. Checked: the job's
// progress on rt/pbd/jobs, the stored model with the robot grasps recognised
// from the fingertip-tracker topic (and without them when a session has no
// tracker stream; malformed tracker messages counted), the report, refused requests,
// and the failures a user must see (devices stops mid-stream, perception
// silent, pbd-learning killed with SIGKILL and restarted).

#include <signal.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <fstream>
#include <random>
#include <thread>

#include <nlohmann/json.hpp>

#include "pbd/api/model_json.hpp"
#include "pbd/api/scene.hpp"
#include "pbd/bundle/bundle.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"
#include "pbd/sim/demonstration/demonstration.hpp"
#include "pbd/sim/devices/task_script.hpp"
#include "pbd/store/model_store.hpp"
#include "process.hpp"
#include "test_env.hpp"

namespace pbd::test {
namespace {

using namespace std::chrono_literals;
namespace dds = common::dds;
constexpr auto kGuard = 60s;  // hang guard only

// The pour, performed by a subject the committed spotter was not trained on.
const sim::TaskRecording& pour() {
  static const sim::TaskRecording rec = [] {
    std::mt19937_64 rng(4242);
    const auto subjects = sim::make_glove_subjects(1, 777);
    sim::GloveSimulator simulator(778);
    return sim::perform(simulator, subjects[0], sim::pour_script(rng));
  }();
  return rec;
}

// Its glove streams and the fingertip tracker following them (a tracker
// subject the committed grasp recogniser was not trained on: seed 777),
// and the tracker's truth.
struct PourStreams {
  bundle::BundleStreams streams;
  nlohmann::json tracker_grasps;
};
const PourStreams& pour_streams() {
  static const PourStreams s = [] {
    sim::DemonstrationRenderOptions o;
    o.fps = 1;
    o.tracker_seed = 777;
    const sim::DemonstrationRenderer r(pour(), o);
    return PourStreams{
        r.streams(), nlohmann::json::parse(r.info("pour", "pour").truth_json).at("tracker_grasps")};
  }();
  return s;
}

struct Peer {
  Peer()
      : participant(domain()),
        session_topic(participant, common::kSessionTopic),
        glove_topic(participant, common::kGloveTopic),
        tracker_topic(participant, common::kTrackerTopic),
        attention_topic(participant, common::kAttentionTopic),
        report_topic(participant, common::kObjectReportTopic),
        job_topic(participant, common::kJobTopic),
        session_writer(participant, session_topic, dds::Qos::command()),
        glove_writer(participant, glove_topic, dds::Qos::sensor_replay()),
        tracker_writer(participant, tracker_topic, dds::Qos::sensor_replay()),
        report_writer(std::make_unique<dds::Writer<pbd_msgs_msg_dds__ObjectReport_>>(
            participant, report_topic, dds::Qos::command())),
        attention_reader(participant, attention_topic, dds::Qos::command()),
        job_reader(participant, job_topic, dds::Qos::state()),
        play(std::make_unique<PlayReplier>(participant, common::kPlayService)),
        start_job(participant, common::kStartJobService) {}

  dds::Participant participant;
  dds::Topic<pbd_msgs_msg_dds__SessionEvent_> session_topic;
  dds::Topic<pbd_msgs_msg_dds__GloveSample_> glove_topic;
  dds::Topic<pbd_msgs_msg_dds__TrackerSample_> tracker_topic;
  dds::Topic<pbd_msgs_msg_dds__AttentionPointEvent_> attention_topic;
  dds::Topic<pbd_msgs_msg_dds__ObjectReport_> report_topic;
  dds::Topic<pbd_msgs_msg_dds__JobStatus_> job_topic;
  dds::Writer<pbd_msgs_msg_dds__SessionEvent_> session_writer;
  dds::Writer<pbd_msgs_msg_dds__GloveSample_> glove_writer;
  dds::Writer<pbd_msgs_msg_dds__TrackerSample_> tracker_writer;
  std::unique_ptr<dds::Writer<pbd_msgs_msg_dds__ObjectReport_>>
      report_writer;  // reset: no pbd-perception
  dds::Reader<pbd_msgs_msg_dds__AttentionPointEvent_> attention_reader;
  dds::Reader<pbd_msgs_msg_dds__JobStatus_> job_reader;
  using PlayReplier =
      dds::Replier<pbd_msgs_srv_dds__Play_Request_, pbd_msgs_srv_dds__Play_Response_>;
  std::unique_ptr<PlayReplier> play;  // reset: no pbd-devices
  dds::Requester<pbd_msgs_srv_dds__StartJob_Request_, pbd_msgs_srv_dds__StartJob_Response_>
      start_job;

  std::map<std::string, nlohmann::json> jobs;  // latest status per job

  void event(const std::string& session, const char* kind, const std::string& manifest = "") {
    pbd_msgs_msg_dds__SessionEvent_ ev{};
    ev.session = const_cast<char*>(session.c_str());
    ev.kind = const_cast<char*>(kind);
    ev.manifest_json = const_cast<char*>(manifest.c_str());
    ev.message = const_cast<char*>("");
    session_writer.write(ev);
  }

  // Plays the first `fraction` of the pour as `session`, both hands' glove
  // and (with `tracker`) tracker samples merged in device time as
  // pbd-devices plays them; "end" only for a whole playback. With
  // `malformed`, two broken tracker messages early on: a NaN fingertip and
  // a hand that does not exist.
  void play_pour(const std::string& session, double fraction = 1.0, bool tracker = true,
                 bool malformed = false) {
    const auto& ps = pour_streams();
    const nlohmann::json manifest = {{"format", "pbd.bundle"},
                                     {"name", "pour, subject 777"},
                                     {"task", "pour"},
                                     {"world_to_table", api::to_json(sim::world_to_table())},
                                     {"duration_s", ps.streams.glove[1].back().stamp_s}};
    event(session, "start", manifest.dump());
    std::vector<bundle::PlaybackItem> all = bundle::playback_order(ps.streams, {});
    const auto n = static_cast<std::size_t>(fraction * static_cast<double>(all.size()));
    std::uint64_t glove_seq = 0, tracker_seq = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto& item = all[i];
      const auto h = static_cast<std::size_t>(item.hand);
      if (item.kind == bundle::PlaybackKind::kGlove) {
        pbd_msgs_msg_dds__GloveSample_ m{};
        common::fill_header(m.header, session, glove_seq++, item.stamp_s);
        common::to_msg(ps.streams.glove[h][item.index], item.hand, m);
        glove_writer.write(m);
      } else if (item.kind == bundle::PlaybackKind::kTracker && tracker) {
        pbd_msgs_msg_dds__TrackerSample_ m{};
        common::fill_header(m.header, session, tracker_seq++, item.stamp_s);
        common::to_msg((*ps.streams.tracker)[h][item.index], item.hand, m);
        tracker_writer.write(m);
        if (malformed && tracker_seq == 10) {
          m.tips[4] = std::nan("");
          common::fill_header(m.header, session, tracker_seq++, item.stamp_s);
          tracker_writer.write(m);
          m.tips[4] = 0;
          m.hand = 5;
          common::fill_header(m.header, session, tracker_seq++, item.stamp_s);
          tracker_writer.write(m);
        }
      }
    }
    if (fraction >= 1.0) event(session, "end");
  }

  // Answers every waiting AP as perception would, from the simulator's truth
  // (none without a report writer).
  int answer_aps() {
    int n = 0;
    if (!report_writer) return n;
    attention_reader.take_each(
        [&](const pbd_msgs_msg_dds__AttentionPointEvent_& ap, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          const Eigen::Vector3d p(ap.position[0], ap.position[1], ap.position[2]);
          const auto seen = pour().seen_at(ap.stamp_s, p);
          const std::string json = seen ? api::to_json(*seen).dump() : "";
          const std::string session = common::str(ap.session);
          pbd_msgs_msg_dds__ObjectReport_ r{};
          r.session = const_cast<char*>(session.c_str());
          r.index = ap.index;
          r.status = seen ? 0 : 1;
          r.message = const_cast<char*>(seen ? "" : "nothing on the table there");
          r.object_json = const_cast<char*>(json.c_str());
          report_writer->write(r);
          ++n;
        });
    return n;
  }

  void take_jobs() {
    job_reader.take_each([&](const pbd_msgs_msg_dds__JobStatus_& m, const dds_sample_info_t& info) {
      if (!info.valid_data) return;
      jobs[common::str(m.job_id)] = {
          {"state", common::str(m.state)},
          {"progress", m.progress},
          {"message", common::str(m.message)},
          {"model_id", common::str(m.model_id)},
          {"model_version", m.model_version},
          {"stage", common::str(m.stage)},
          {"detail", nlohmann::json::parse(common::str(m.detail_json), nullptr, false)}};
    });
  }

  // start_job; returns (status, field).
  std::pair<int, std::string> submit(const std::string& id, const std::string& job_dir,
                                     double rate = 0) {
    pbd_msgs_srv_dds__StartJob_Request_ req{};
    req.job_id = const_cast<char*>(id.c_str());
    req.bundle_path = const_cast<char*>("test-bundle");
    req.job_dir = const_cast<char*>(job_dir.c_str());
    req.rate = rate;
    auto rep = start_job.call(req, 10s);
    if (!rep) return {-1, rep.error().message};
    return {rep.value()->status, common::str(rep.value()->field)};
  }
};

class LearningServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        std::filesystem::temp_directory_path() / ("pbd-learning-test-" + std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_ / "jobs");
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::unique_ptr<Process> start_learning(const std::string& tag,
                                          const std::map<std::string, std::string>& extra = {}) {
    std::map<std::string, std::string> env = {
        {"PBD_STORE_URL", "sqlite:" + (dir_ / "models.db").string()},
        {"PBD_JOBS_DIR", (dir_ / "jobs").string()},
        {"PBD_LEARNING_STREAM_TIMEOUT_S", "2"},
        {"PBD_LEARNING_REPORT_TIMEOUT_S", "2"}};
    for (auto& [k, v] : extra) env[k] = v;
    return std::make_unique<Process>(
        "learning-" + tag, std::vector<std::string>{std::string(PBD_BIN_DIR) + "/pbd-learning"},
        env, log_dir());
  }
  std::string job_dir(const std::string& id) {
    const auto d = dir_ / "jobs" / id;
    std::filesystem::create_directories(d);
    return d.string();
  }
  // Serves play requests with `player` (on this thread), answers APs when
  // `answer`, until job `id` is terminal.
  nlohmann::json run_until_done(Peer& peer, const std::string& id,
                                const std::function<void(const std::string&)>& player,
                                bool answer = true) {
    nlohmann::json last;
    const bool done = eventually(
        [&] {
          std::vector<std::string> sessions;
          if (peer.play)
            peer.play->serve([&](const pbd_msgs_srv_dds__Play_Request_& req,
                                 pbd_msgs_srv_dds__Play_Response_& rep) {
              sessions.push_back(common::str(req.session));
              rep.status = 0;
              rep.message = const_cast<char*>("");
              rep.field = const_cast<char*>("");
            });
          for (const auto& s : sessions) player(s);
          if (answer) peer.answer_aps();
          peer.take_jobs();
          if (peer.jobs.count(id) == 0) return false;
          last = peer.jobs.at(id);
          return last.at("state") == "succeeded" || last.at("state") == "failed";
        },
        kGuard);
    EXPECT_TRUE(done) << "job " << id << " never ended; last status " << last.dump();
    return last;
  }

  std::filesystem::path dir_;
};

TEST_F(LearningServiceTest, LearnsAndStoresThePourAndRefusesBadRequests) {
  Peer peer;
  auto learning = start_learning("main");
  ASSERT_TRUE(peer.start_job.wait_for_service(kGuard)) << learning->err();

  // Refused, naming the field, nothing queued.
  EXPECT_EQ(peer.submit("bad id!", job_dir("x")), (std::pair<int, std::string>{1, "job_id"}));
  EXPECT_EQ(peer.submit("job-nodir", (dir_ / "missing").string()),
            (std::pair<int, std::string>{1, "job_dir"}));
  EXPECT_EQ(peer.submit("job-rate", job_dir("job-rate"), -1),
            (std::pair<int, std::string>{1, "rate"}));

  ASSERT_EQ(peer.submit("job-1", job_dir("job-1")), (std::pair<int, std::string>{0, ""}));
  const auto done = run_until_done(
      peer, "job-1", [&](const std::string& s) { peer.play_pour(s, 1.0, true, true); });
  ASSERT_EQ(done.at("state"), "succeeded") << done.dump(2) << learning->err();
  EXPECT_EQ(done.at("model_id"), "pour");
  EXPECT_EQ(done.at("model_version"), 1);
  EXPECT_EQ(done.at("progress"), 1.0);
  const auto& detail = done.at("detail");
  EXPECT_GE(detail.at("attention_points").get<int>(), 2) << detail.dump(2);
  EXPECT_EQ(detail.at("recognised"), detail.at("attention_points")) << detail.dump(2);
  // Every tracker sample arrived; the two malformed ones were counted and dropped.
  const auto& tracker = *pour_streams().streams.tracker;
  EXPECT_EQ(detail.at("tracker_samples").at("left"), tracker[0].size()) << detail.dump(2);
  EXPECT_EQ(detail.at("tracker_samples").at("right"), tracker[1].size()) << detail.dump(2);
  EXPECT_EQ(detail.at("rejected_tracker_samples").at("malformed"), 2) << detail.dump(2);
  EXPECT_EQ(detail.at("grasps").at("source"), "fingertip tracker") << detail.dump(2);
  EXPECT_EQ(detail.at("grasps").at("recognised"), detail.at("attention_points")) << detail.dump(2);
  EXPECT_EQ(detail.at("grasps").at("unrecognised"), 0) << detail.dump(2);

  // The stored model is the one the job describes: both objects, the pour.
  auto store = store::open_store("sqlite:" + (dir_ / "models.db").string());
  auto got = store->get("pour");
  ASSERT_TRUE(got) << got.error().message;
  const auto& m = got.value();
  EXPECT_EQ(m.provenance.demonstration_id, "job-1");
  std::set<std::string> labels;
  for (const auto& o : m.objects) labels.insert(o.label);
  EXPECT_TRUE(labels.count("cup") == 1 && labels.count("bottle") == 1) << api::to_json(m).dump(1);
  const bool pours = std::any_of(m.actions.begin(), m.actions.end(), [](const api::HandAction& a) {
    return a.action_symbol.value == api::ActionSymbol::kPour;
  });
  EXPECT_TRUE(pours) << api::to_json(m).dump(1);
  EXPECT_EQ(detail.at("description").size(), m.steps.size());
  // Each step names the robot grasp the tracker's truth has for its object
  // (the pour: both wraps), recognised from the tracker topic.
  std::map<std::string, std::string> truth;
  for (const auto& g : pour_streams().tracker_grasps) truth[g.at("object")] = g.at("robot_grasp");
  ASSERT_EQ(truth.size(), 2u);
  for (const auto& st : m.steps) {
    const auto* o = m.find_object(st.object);
    ASSERT_NE(o, nullptr) << api::to_json(m).dump(1);
    ASSERT_TRUE(st.grasp.has_value()) << o->label;
    EXPECT_EQ(api::to_string(*st.grasp), truth.at(o->label)) << o->label;
  }

  // The report and the record are on disk.
  std::ifstream report(dir_ / "jobs" / "job-1" / "report.html");
  std::stringstream html;
  html << report.rdbuf();
  EXPECT_NE(html.str().find("<h2>The task</h2>"), std::string::npos);
  EXPECT_NE(html.str().find("bottle"), std::string::npos);
  std::ifstream record(dir_ / "jobs" / "job-1" / "job.json");
  EXPECT_EQ(nlohmann::json::parse(record).at("state"), "succeeded");

  // The same demonstration again without its tracker stream: a second
  // version of the model, the same actions, no robot grasps.
  ASSERT_EQ(peer.submit("job-2", job_dir("job-2")).first, 0);
  const auto plain =
      run_until_done(peer, "job-2", [&](const std::string& s) { peer.play_pour(s, 1.0, false); });
  EXPECT_EQ(plain.at("model_version"), 2);
  EXPECT_NE(
      plain.at("detail").at("grasps").at("source").get<std::string>().find("no tracker stream"),
      std::string::npos)
      << plain.dump(2);
  auto second = store->get("pour", 2);
  ASSERT_TRUE(second) << second.error().message;
  EXPECT_EQ(second.value().actions.size(), m.actions.size());
  for (const auto& a : second.value().actions) EXPECT_FALSE(a.robot_grasp.has_value());

  learning->signal(SIGTERM);
  EXPECT_EQ(learning->wait(kGuard), 0) << learning->err();
}

TEST_F(LearningServiceTest, FailuresOfTheOtherServicesEndTheJobWithAClearMessage) {
  Peer peer;
  auto learning = start_learning("failures");
  ASSERT_TRUE(peer.start_job.wait_for_service(kGuard)) << learning->err();

  // The player stops half way (pbd-devices killed): the job fails, naming devices.
  ASSERT_EQ(peer.submit("job-cut", job_dir("job-cut")).first, 0);
  auto st = run_until_done(peer, "job-cut", [&](const std::string& s) { peer.play_pour(s, 0.5); });
  EXPECT_EQ(st.at("state"), "failed");
  EXPECT_NE(st.at("message").get<std::string>().find("pbd-devices"), std::string::npos)
      << st.dump();

  // Perception there but never answering: the job fails after the timeout, naming perception;
  // nothing stored.
  ASSERT_EQ(peer.submit("job-silent", job_dir("job-silent")).first, 0);
  st = run_until_done(
      peer, "job-silent", [&](const std::string& s) { peer.play_pour(s); }, false);
  EXPECT_EQ(st.at("state"), "failed");
  EXPECT_NE(
      st.at("message").get<std::string>().find("pbd-perception is running but did not answer"),
      std::string::npos)
      << st.dump();
  auto store = store::open_store("sqlite:" + (dir_ / "models.db").string());
  EXPECT_TRUE(store->list().empty());

  // No perception at all (its report writer gone): the job fails saying so, not waiting out the
  // timeout.
  peer.report_writer.reset();
  ASSERT_EQ(peer.submit("job-noperception", job_dir("job-noperception")).first, 0);
  st = run_until_done(
      peer, "job-noperception", [&](const std::string& s) { peer.play_pour(s); }, false);
  EXPECT_EQ(st.at("state"), "failed");
  EXPECT_NE(st.at("message").get<std::string>().find("pbd-perception is not running"),
            std::string::npos)
      << st.dump();
  EXPECT_TRUE(store->list().empty());

  // Nobody plays (no pbd-devices at all): the job fails, naming devices.
  peer.play.reset();
  ASSERT_EQ(peer.submit("job-nodevices", job_dir("job-nodevices")).first, 0);
  st = run_until_done(peer, "job-nodevices", [](const std::string&) {});
  EXPECT_EQ(st.at("state"), "failed");
  EXPECT_NE(st.at("message").get<std::string>().find("pbd-devices is not running"),
            std::string::npos)
      << st.dump();
  learning->signal(SIGTERM);
  EXPECT_EQ(learning->wait(kGuard), 0) << learning->err();
}

TEST_F(LearningServiceTest, AJobInterruptedBySigkillCompletesAfterARestart) {
  Peer peer;
  auto learning = start_learning("killed");
  ASSERT_TRUE(peer.start_job.wait_for_service(kGuard)) << learning->err();
  ASSERT_EQ(peer.submit("job-k", job_dir("job-k")).first, 0);
  // Half the stream, then pbd-learning dies.
  ASSERT_TRUE(eventually(
      [&] {
        std::string session;
        peer.play->serve(
            [&](const pbd_msgs_srv_dds__Play_Request_& req, pbd_msgs_srv_dds__Play_Response_& rep) {
              session = common::str(req.session);
              rep.message = const_cast<char*>("");
              rep.field = const_cast<char*>("");
            });
        if (!session.empty())
          peer.play_pour(session, 0.5);  // after the reply, as pbd-devices plays
        return !session.empty();
      },
      kGuard));
  learning->signal(SIGKILL);
  learning->wait(kGuard);
  std::ifstream record(dir_ / "jobs" / "job-k" / "job.json");
  EXPECT_EQ(nlohmann::json::parse(record).at("state"), "playing")
      << "the record shows the job unfinished";

  auto restarted = start_learning("restarted");
  const auto st = run_until_done(peer, "job-k", [&](const std::string& s) { peer.play_pour(s); });
  EXPECT_EQ(st.at("state"), "succeeded") << st.dump(2) << restarted->err();
  EXPECT_EQ(st.at("model_id"), "pour");
  std::ifstream again(dir_ / "jobs" / "job-k" / "job.json");
  EXPECT_EQ(nlohmann::json::parse(again).at("attempts"), 2);
  restarted->signal(SIGTERM);
  EXPECT_EQ(restarted->wait(kGuard), 0) << restarted->err();
}

}  // namespace
}  // namespace pbd::test
