#include "job_runner.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "pbd/api/error.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/api/scene.hpp"
#include "pbd/api/version.hpp"
#include "pbd/learning/session/session.hpp"
#include "pbd/learning/tasks/abstraction.hpp"
#include "report.hpp"

namespace pbd::learning_service {

namespace dds = common::dds;
using Clock = std::chrono::steady_clock;
using PlayRequester =
    dds::Requester<pbd_msgs_srv_dds__Play_Request_, pbd_msgs_srv_dds__Play_Response_>;

namespace {

std::chrono::nanoseconds seconds(double s) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(s));
}

// A model id from the demonstration's task ("pour", "table_setting"), else
// its name (other characters become '-'): demonstrations of one task are
// versions of one model. The job id when nothing usable is left.
std::string model_id_for(const nlohmann::json& manifest, const std::string& job_id) {
  std::string out;
  const char* key = manifest.contains("task") && manifest.at("task").is_string() ? "task" : "name";
  if (manifest.contains(key) && manifest.at(key).is_string()) {
    for (const char c : manifest.at(key).get<std::string>()) {
      const bool ok =
          std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-';
      out += ok ? c : '-';
    }
  }
  if (out.empty() || out.size() > 100) out = "task-" + job_id;
  return out;
}

// What the job's detail says about the grasps: how many were recognised
// and why the others were not.
nlohmann::json grasp_detail(const learning::SessionLearner& learner, bool have_recogniser) {
  const auto c = learner.counts();
  nlohmann::json notes = nlohmann::json::array();
  for (const auto& o : learner.grasps()) {
    if (o.result) continue;
    const auto& g = learner.gestures()[o.gesture];
    notes.push_back(fmt::format("{} {} at {:.2f} s: {}", api::to_string(g.hand),
                                api::to_string(g.gesture), g.start_s, o.note));
  }
  std::string source = "fingertip tracker";
  if (!have_recogniser) {
    source = "none (no grasp recogniser loaded)";
  } else if (c.tracker_samples[0] + c.tracker_samples[1] == 0) {
    source = "none (the session has no tracker stream)";
  }
  return {{"source", source},
          {"recognised", c.grasps_recognised},
          {"unrecognised", c.grasps_unrecognised},
          {"notes", notes}};
}

}  // namespace

// The worker's DDS entities: created once, so that readers are matched with
// pbd-devices' and pbd-perception's writers before the first job plays.
struct JobRunner::Streams {
  explicit Streams(const dds::Participant& p)
      : session_topic(p, common::kSessionTopic),
        glove_topic(p, common::kGloveTopic),
        tracker_topic(p, common::kTrackerTopic),
        attention_topic(p, common::kAttentionTopic),
        report_topic(p, common::kObjectReportTopic),
        job_topic(p, common::kJobTopic),
        session_reader(p, session_topic, dds::Qos::command()),
        glove_reader(p, glove_topic, dds::Qos::sensor_replay()),
        tracker_reader(p, tracker_topic, dds::Qos::sensor_replay()),
        report_reader(p, report_topic, dds::Qos::command()),
        attention_writer(p, attention_topic, dds::Qos::command()),
        job_writer(p, job_topic, dds::Qos::state()),
        session_cond(session_reader),
        glove_cond(glove_reader),
        tracker_cond(tracker_reader),
        report_cond(report_reader),
        wake(p),
        waitset(p),
        play(p, common::kPlayService) {
    waitset.attach(session_cond, 1);
    waitset.attach(glove_cond, 2);
    waitset.attach(report_cond, 3);
    waitset.attach(wake, 4);
    waitset.attach(tracker_cond, 5);
  }

  dds::Topic<pbd_msgs_msg_dds__SessionEvent_> session_topic;
  dds::Topic<pbd_msgs_msg_dds__GloveSample_> glove_topic;
  dds::Topic<pbd_msgs_msg_dds__TrackerSample_> tracker_topic;
  dds::Topic<pbd_msgs_msg_dds__AttentionPointEvent_> attention_topic;
  dds::Topic<pbd_msgs_msg_dds__ObjectReport_> report_topic;
  dds::Topic<pbd_msgs_msg_dds__JobStatus_> job_topic;
  dds::Reader<pbd_msgs_msg_dds__SessionEvent_> session_reader;
  dds::Reader<pbd_msgs_msg_dds__GloveSample_> glove_reader;
  dds::Reader<pbd_msgs_msg_dds__TrackerSample_> tracker_reader;
  dds::Reader<pbd_msgs_msg_dds__ObjectReport_> report_reader;
  dds::Writer<pbd_msgs_msg_dds__AttentionPointEvent_> attention_writer;
  dds::Writer<pbd_msgs_msg_dds__JobStatus_> job_writer;
  dds::ReadCondition session_cond;
  dds::ReadCondition glove_cond;
  dds::ReadCondition tracker_cond;
  dds::ReadCondition report_cond;
  dds::GuardCondition wake;
  dds::WaitSet waitset;
  // Declared (so created) after the sample readers: Cyclone announces a
  // participant's readers in creation order over one reliable discovery
  // writer, so once pbd-devices has matched this requester's reply reader
  // (ReplyReaders::await, before it starts the playback) its sample writers
  // have matched the readers above, and a playback's first samples are not
  // lost to discovery (volatile topics keep nothing for a late reader).
  PlayRequester play;
};

JobRunner::JobRunner(dds::Participant& participant, std::shared_ptr<spdlog::logger> log,
                     learning::SpotterModel spotter,
                     std::optional<learning::GraspRecognizer> grasps,
                     std::unique_ptr<store::ModelStore> store, RunnerSettings settings)
    : participant_(participant),
      log_(std::move(log)),
      network_(std::move(spotter.primitives), spotter.network),
      grasps_(std::move(grasps)),
      store_(std::move(store)),
      settings_(settings),
      streams_(std::make_unique<Streams>(participant)) {}

JobRunner::~JobRunner() { stop(); }

void JobRunner::publish(Job& job, const std::string& state, double progress,
                        const std::string& stage) {
  job.state = state;
  job.progress = std::clamp(progress, 0.0, 1.0);
  job.stage = stage;
  try {
    save_record(job);
  } catch (const std::exception& e) {
    log_->error("job {}: {}", job.id, e.what());
  }
  const std::string detail = job.detail.dump();
  pbd_msgs_msg_dds__JobStatus_ msg{};
  msg.job_id = const_cast<char*>(job.id.c_str());
  msg.state = const_cast<char*>(job.state.c_str());
  msg.progress = job.progress;
  msg.stage = const_cast<char*>(job.stage.c_str());
  msg.message = const_cast<char*>(job.message.c_str());
  msg.model_id = const_cast<char*>(job.model_id.c_str());
  msg.model_version = job.model_version;
  msg.detail_json = const_cast<char*>(detail.c_str());
  msg.stamp = common::now_stamp();
  streams_->job_writer.write(msg);
}

void JobRunner::fail(Job& job, const std::string& message) {
  job.message = message;
  log_->warn("job {} failed: {}", job.id, message);
  publish(job, kFailed, job.progress, "failed");
}

std::string JobRunner::submit(Job job, std::string& field) {
  {
    std::lock_guard lock(mu_);
    if (stopping_) {
      field = "";
      return "pbd-learning is stopping";
    }
    if (known_.count(job.id) != 0) {
      field = "job_id";
      return "job '" + job.id + "' is already queued or running";
    }
    if (queue_.size() >= settings_.max_queue) {
      field = "";
      return "the job queue is full (" + std::to_string(settings_.max_queue) + " jobs waiting)";
    }
    known_.insert(job.id);
  }
  publish(job, kQueued, 0.0, "waiting for its turn");
  {
    std::lock_guard lock(mu_);
    queue_.push_back(std::move(job));
  }
  cv_.notify_one();
  streams_->wake.trigger();
  return {};
}

void JobRunner::recover(const std::filesystem::path& jobs_dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(jobs_dir, ec)) return;
  std::vector<Job> found;
  for (const auto& entry : std::filesystem::directory_iterator(jobs_dir, ec)) {
    auto job = load_record(entry.path() / "job.json");
    if (job && !terminal(job->state)) found.push_back(std::move(*job));
  }
  std::sort(found.begin(), found.end(), [](const Job& a, const Job& b) { return a.id < b.id; });
  for (auto& job : found) {
    if (job.attempts >= settings_.max_attempts) {
      fail(job, "gave up after " + std::to_string(job.attempts) +
                    " attempts (pbd-learning stopped during each)");
      continue;
    }
    log_->info("job {} was {} when pbd-learning stopped: running it again", job.id, job.state);
    std::string field;
    const std::string refused = submit(std::move(job), field);
    if (!refused.empty()) log_->warn("could not re-queue a job: {}", refused);
  }
}

void JobRunner::start() {
  thread_ = std::thread([this] { run(); });
}

void JobRunner::stop() {
  {
    std::lock_guard lock(mu_);
    if (stopping_ && !thread_.joinable()) return;
    stopping_ = true;
  }
  cv_.notify_all();
  streams_->wake.trigger();
  if (thread_.joinable()) thread_.join();
}

void JobRunner::run() {
  for (;;) {
    std::optional<Job> job;
    {
      std::lock_guard lock(mu_);
      if (stopping_) return;
      if (!queue_.empty()) {
        job = std::move(queue_.front());
        queue_.pop_front();
      }
    }
    if (job) {
      try {
        run_job(*job);
      } catch (const std::exception& e) {
        fail(*job, std::string("internal error: ") + e.what());
      }
      std::lock_guard lock(mu_);
      known_.erase(job->id);
      continue;
    }
    // Idle: keep the sensor readers drained, so that a session nobody
    // learns from (a live simulation someone watches) never blocks pbd-devices.
    streams_->waitset.wait(std::chrono::milliseconds(200));
    streams_->wake.take();
    streams_->glove_reader.take_each([](const auto&, const auto&) {});
    streams_->tracker_reader.take_each([](const auto&, const auto&) {});
    streams_->session_reader.take_each([](const auto&, const auto&) {});
    streams_->report_reader.take_each([](const auto&, const auto&) {});
  }
}

void JobRunner::run_job(Job& job) {
  auto& s = *streams_;
  ++job.attempts;
  job.message.clear();
  job.detail = nlohmann::json::object();
  // Each run plays as its own session: after a restart, the playback a
  // killed pbd-learning had asked for may still be running under the old
  // one, and its samples must not mix with the new run's.
  const std::string session =
      job.attempts == 1 ? job.id : job.id + ".run" + std::to_string(job.attempts);
  log_->info("job {}: playing {} as session {} (attempt {})", job.id, job.bundle_path, session,
             job.attempts);
  publish(job, kPlaying, 0.02, "asking pbd-devices to play the demonstration");

  // Ask pbd-devices to play it.
  if (!s.play.wait_for_service(
          std::chrono::milliseconds(static_cast<int>(settings_.play_timeout_s * 1000)))) {
    return fail(job, "pbd-devices is not running (no replier for " +
                         std::string(common::kPlayService) + ")");
  }
  pbd_msgs_srv_dds__Play_Request_ req{};
  req.session = const_cast<char*>(session.c_str());
  req.source = const_cast<char*>(job.bundle_path.c_str());
  req.rate = job.rate;
  auto reply = s.play.call(req, seconds(settings_.play_timeout_s));
  if (!reply) {
    if (reply.error().code == common::dds::RequestErrorCode::kNoService) {
      return fail(job, "pbd-devices is not running (" + reply.error().message + ")");
    }
    return fail(job, "pbd-devices did not start playing: " + reply.error().message);
  }
  if (reply.value()->status != 0) {
    const std::string field = common::str(reply.value()->field);
    return fail(job, "pbd-devices refused the bundle: " + common::str(reply.value()->message) +
                         (field.empty() ? "" : " (field " + field + ")"));
  }

  // Stream: spot online, ask perception at each AP.
  std::optional<learning::SessionLearner> learner;
  nlohmann::json manifest;
  std::vector<std::pair<api::Hand, api::GloveSample>> early;  // samples before "start" arrived
  std::vector<std::pair<api::Hand, api::TrackerSample>> early_tracker;
  // Tracker messages with a non-finite value or no such hand: dropped before the learner.
  std::uint64_t tracker_malformed = 0;
  std::vector<learning::AttentionRequest> requests;
  std::map<int, std::vector<std::string>> pictures;
  std::map<int, std::string> report_notes;
  double duration_s = 0, latest_s = 0;
  bool ended = false;
  // "end" comes on its own topic: samples written before it may still be on
  // their way, so the stream is over once none came for a moment after it.
  std::optional<Clock::time_point> end_seen;
  constexpr auto kEndGrace = std::chrono::milliseconds(300);
  std::uint64_t late = 0;
  auto last_data = Clock::now();
  auto next_progress = Clock::now();
  std::string aborted;
  std::string analysis_failure;  // the first AP perception could not analyse

  const auto send_requests = [&] {
    for (const auto& r : requests) {
      pbd_msgs_msg_dds__AttentionPointEvent_ ev{};
      ev.session = const_cast<char*>(session.c_str());
      ev.index = static_cast<std::uint32_t>(r.index);
      ev.action_index = r.ap.action_index;
      ev.kind = const_cast<char*>("before_grasp");
      ev.stamp_s = r.ap.stamp_s;
      for (int i = 0; i < 3; ++i) ev.position[i] = r.ap.position[i];
      ev.hand = static_cast<std::uint8_t>(r.ap.hand);
      ev.job_dir = const_cast<char*>(job.job_dir.c_str());
      s.attention_writer.write(ev);
      log_->debug("job {}: AP {} at {:.2f} s, hand {}", job.id, r.index, r.ap.stamp_s,
                  api::to_string(r.ap.hand));
    }
    requests.clear();
  };
  const auto take_reports = [&] {
    s.report_reader.take_each(
        [&](const pbd_msgs_msg_dds__ObjectReport_& m, const dds_sample_info_t& info) {
          if (!info.valid_data || common::str(m.session) != session || !learner) return;
          const int index = static_cast<int>(m.index);
          auto& pics = pictures[index];
          for (std::uint32_t i = 0; i < m.pictures._length; ++i)
            pics.push_back(common::str(m.pictures._buffer[i]));
          std::optional<api::ObjectModel> object;
          if (m.status == 0) {
            try {
              object = api::object_model_from_json(
                  nlohmann::json::parse(common::str(m.object_json)), "object_json");
              object->id = "seen";  // the task model assigns ids
            } catch (const std::exception& e) {
              report_notes[index] = std::string("unreadable object model: ") + e.what();
            }
          } else {
            report_notes[index] = common::str(m.message);
            // Status 2 (frames not available) and 3 (analysis error): the model
            // would lack an object the demonstration had, so the job fails.
            if (m.status >= 2 && analysis_failure.empty()) {
              analysis_failure = "pbd-perception could not analyse attention point " +
                                 std::to_string(index) + ": " + common::str(m.message);
            }
          }
          try {
            learner->set_object(index, std::move(object));
          } catch (const api::InputError& e) {
            log_->warn("job {}: object report for an AP never asked for: {}", job.id, e.what());
          }
        });
  };
  const auto push = [&](api::Hand hand, const api::GloveSample& sample) {
    if (learner->finished()) {
      ++late;
      return;
    }
    latest_s = std::max(latest_s, sample.stamp_s);
    learner->push(hand, sample, requests);
  };
  const auto push_tracker = [&](api::Hand hand, const api::TrackerSample& sample) {
    if (learner->finished()) {
      ++late;
      return;
    }
    learner->push_tracker(hand, sample);
  };

  while (!ended) {
    {
      std::lock_guard lock(mu_);
      if (stopping_) return fail(job, "pbd-learning was stopped during the job");
    }
    s.waitset.wait(std::chrono::milliseconds(100));
    s.wake.take();
    s.session_reader.take_each(
        [&](const pbd_msgs_msg_dds__SessionEvent_& ev, const dds_sample_info_t& info) {
          if (!info.valid_data || common::str(ev.session) != session) return;
          const std::string kind = common::str(ev.kind);
          if (kind == "start" && !learner) {
            try {
              manifest = nlohmann::json::parse(common::str(ev.manifest_json));
              learning::SessionOptions options;
              options.latency_frames = settings_.latency_frames;
              options.rough.grasp_lead_s = settings_.grasp_lead_s;
              options.rough.world_to_table =
                  api::pose_from_json(manifest.at("world_to_table"), "manifest.world_to_table");
              options.hand_calibration_s = settings_.hand_calibration_s;
              if (manifest.contains("duration_s") && manifest.at("duration_s").is_number()) {
                duration_s = manifest.at("duration_s").get<double>();
              }
              learner.emplace(network_, options, grasps_ ? &*grasps_ : nullptr);
              last_data = Clock::now();  // the stream's watchdog starts with the session
            } catch (const std::exception& e) {
              aborted = std::string("the session's manifest is unusable: ") + e.what();
            }
          } else if (kind == "end") {
            end_seen = Clock::now();
          } else if (kind == "aborted") {
            aborted = "pbd-devices aborted the playback: " + common::str(ev.message);
          }
        });
    s.glove_reader.take_each(
        [&](const pbd_msgs_msg_dds__GloveSample_& m, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          if (common::str(m.header.session) != session) return;  // another session: not this job's
          last_data = Clock::now();
          api::Hand hand{};
          const auto sample = common::from_msg(m, hand);
          if (!sample) return;  // counted by nobody: a corrupt message; the spotter never sees it
          if (!learner) {
            if (early.size() < 100000) early.emplace_back(hand, *sample);
            return;
          }
          push(hand, *sample);
        });
    s.tracker_reader.take_each(
        [&](const pbd_msgs_msg_dds__TrackerSample_& m, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          if (common::str(m.header.session) != session) return;
          last_data = Clock::now();
          api::Hand hand{};
          const auto sample = common::from_msg(m, hand);
          if (!sample) {
            ++tracker_malformed;
            return;
          }
          if (!learner) {
            if (early_tracker.size() < 100000) early_tracker.emplace_back(hand, *sample);
            return;
          }
          push_tracker(hand, *sample);
        });
    if (learner && !early.empty()) {
      for (const auto& [hand, sample] : early) push(hand, sample);
      early.clear();
    }
    if (learner && !early_tracker.empty()) {
      for (const auto& [hand, sample] : early_tracker) push_tracker(hand, sample);
      early_tracker.clear();
    }
    if (!aborted.empty()) return fail(job, aborted);
    if (end_seen && Clock::now() - std::max(*end_seen, last_data) > kEndGrace) ended = true;
    if (learner) {
      if (ended) learner->finish(requests);
      send_requests();
      take_reports();
    }
    const auto now = Clock::now();
    if (!learner && now - last_data > seconds(settings_.start_timeout_s)) {
      return fail(job, "pbd-devices did not start the playback within " +
                           std::to_string(static_cast<int>(settings_.start_timeout_s)) +
                           " s (it plays one bundle at a time: is another one still playing?)");
    }
    if (learner && !ended && now - last_data > seconds(settings_.stream_timeout_s)) {
      return fail(job, "no samples from pbd-devices for " +
                           std::to_string(static_cast<int>(settings_.stream_timeout_s)) +
                           " s: the playback stopped (is pbd-devices running?)");
    }
    if (now >= next_progress && learner) {
      const double f = duration_s > 0 ? std::min(1.0, latest_s / duration_s) : 0.5;
      const auto c = learner->counts();
      job.detail = {{"gestures", c.gestures},
                    {"attention_points", c.attention_points},
                    {"device_time_s", latest_s}};
      publish(job, kPlaying, 0.05 + 0.6 * f,
              "spotting gestures: " + std::to_string(c.gestures) + " so far at " +
                  std::to_string(static_cast<int>(latest_s)) + " s of the demonstration");
      next_progress = now + std::chrono::milliseconds(500);
    }
  }
  if (!learner) return fail(job, "the playback ended without a start event");
  if (late > 0)
    log_->warn("job {}: {} samples came after the end of the stream and were not used", job.id,
               late);
  if (tracker_malformed > 0) {
    log_->warn(
        "job {}: {} tracker samples were malformed (non-finite value or no such hand) and dropped",
        job.id, tracker_malformed);
  }

  // Wait for perception's answers.
  publish(job, kAnalysing, 0.7, "waiting for the object models at the attention points");
  // Perception answers the APs one after the other, each in about a second
  // (more under load, plus seconds to train an object library for a new
  // rig): the wait is for the next answer, not for all of them, so that a
  // long task is not cut short while perception is still at work.
  //
  // A perception that went away is told at once: its report writer is
  // unmatched when it stops, or when its DDS lease runs out after a crash
  // (2 s in deploy/dds/). report_timeout_s bounds the wait on one that is
  // there but does not answer.
  const auto missing_list = [&] {
    std::string list;
    for (int i : learner->unanswered()) list += (list.empty() ? "" : ", ") + std::to_string(i);
    return list;
  };
  auto deadline = Clock::now() + seconds(settings_.report_timeout_s);
  auto perception_seen = Clock::now();  // last time its report writer was matched
  std::size_t left = learner->unanswered().size();
  while (left > 0 && Clock::now() < deadline) {
    {
      std::lock_guard lock(mu_);
      if (stopping_) return fail(job, "pbd-learning was stopped during the job");
    }
    s.waitset.wait(std::chrono::milliseconds(100));
    s.wake.take();
    take_reports();
    if (const std::size_t now_left = learner->unanswered().size(); now_left < left) {
      left = now_left;
      deadline = Clock::now() + seconds(settings_.report_timeout_s);
    }
    if (left == 0) break;
    if (s.report_reader.matched_writers() > 0) {
      perception_seen = Clock::now();
    } else if (Clock::now() - perception_seen >
               seconds(1)) {  // not a writer between two of its lives
      if (!analysis_failure.empty())
        return fail(job, analysis_failure);  // what it said before it went
      return fail(job, "pbd-perception is not running: attention point(s) " + missing_list() +
                           " were not answered");
    }
  }
  if (!analysis_failure.empty()) return fail(job, analysis_failure);
  if (!learner->unanswered().empty()) {
    return fail(job, "no object report from pbd-perception for attention point(s) " +
                         missing_list() + " within " +
                         std::to_string(static_cast<int>(settings_.report_timeout_s)) +
                         " s of the stream's end or its last report (pbd-perception is running but "
                         "did not answer)");
  }

  // Build, store, report.
  publish(job, kStoring, 0.85, "building and storing the task model");
  api::Provenance prov;
  prov.demonstration_id = job.id;
  prov.recorded_at = std::chrono::system_clock::now();
  prov.subject = manifest.value("subject", std::string("unknown"));
  prov.software_version = api::kVersion;
  learning::AttachReport attach;
  api::TaskModel model = learner->build(model_id_for(manifest, job.id), prov, &attach);
  if (manifest.contains("name") && manifest.at("name").is_string())
    model.name = manifest.at("name").get<std::string>();
  const auto c = learner->counts();
  nlohmann::json detail = {
      {"gestures", c.gestures},
      {"attention_points", c.attention_points},
      {"recognised", c.recognised},
      {"actions", model.actions.size()},
      {"objects", model.objects.size()},
      {"samples", {{"left", c.samples[0]}, {"right", c.samples[1]}}},
      {"rejected_samples", {{"left", c.rejected[0]}, {"right", c.rejected[1]}}},
      {"tracker_samples", {{"left", c.tracker_samples[0]}, {"right", c.tracker_samples[1]}}},
      {"rejected_tracker_samples",
       {{"left", c.tracker_rejected[0]},
        {"right", c.tracker_rejected[1]},
        {"malformed", tracker_malformed}}},
      {"description", learning::describe(model)}};
  nlohmann::json notes = nlohmann::json::object();
  for (const auto& [index, note] : report_notes) notes[std::to_string(index)] = note;
  detail["attention_point_notes"] = notes;
  detail["grasps"] = grasp_detail(*learner, grasps_.has_value());
  job.detail = detail;
  if (model.actions.empty()) return fail(job, "no hand action was recognised in the demonstration");
  try {
    auto stored = store_->put(model);
    if (!stored) return fail(job, "the store refused the model: " + stored.error().message);
    job.model_id = stored.value().id;
    job.model_version = stored.value().version;
    model.version = stored.value().version;
  } catch (const api::InputError& e) {
    return fail(job, std::string("the learned model is invalid: ") + e.what());
  } catch (const store::StoreFailure& e) {
    return fail(job, std::string("the model store failed: ") + e.what());
  }
  try {
    write_report(job, model, learner->requests(), pictures, report_notes);
    job.detail["report"] = "report.html";
  } catch (const std::exception& e) {
    log_->error("job {}: the report could not be written: {}", job.id, e.what());
  }
  log_->info("job {}: stored {} version {} ({} actions, {} objects)", job.id, job.model_id,
             job.model_version, model.actions.size(), model.objects.size());
  publish(job, kSucceeded, 1.0,
          "stored " + job.model_id + " version " + std::to_string(job.model_version));
}

}  // namespace pbd::learning_service
