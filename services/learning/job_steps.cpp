// One job's run (JobRunner::run_job), a function per step: ask pbd-devices
// to play the bundle, stream (spot gestures online, send attention points
// to pbd-perception), wait for perception's object reports, build and
// store the task model, write the report.

#include "job_runner.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <utility>
#include <vector>

#include "job_streams.hpp"
#include "pbd/api/error.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/api/scene.hpp"
#include "pbd/api/version.hpp"
#include "pbd/learning/session/session.hpp"
#include "pbd/learning/tasks/abstraction.hpp"
#include "report.hpp"

namespace pbd::learning_service {

using Clock = std::chrono::steady_clock;

namespace {

std::chrono::nanoseconds seconds(double s) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(s));
}

constexpr const char* kStoppedDuringJob = "pbd-learning was stopped during the job";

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

/// One run of a job: its session, the learner once the session started,
/// and what the streams gave so far. Created once pbd-devices has agreed to
/// play (the stream's watchdog starts then).
struct JobRun {
  JobRun(JobStreams& streams, const RunnerSettings& settings,
         const learning::GestureNetwork& network, const learning::GraspRecognizer* grasps,
         spdlog::logger& log, const Job& job, std::string session)
      : s(streams),
        settings(settings),
        network(network),
        grasps(grasps),
        log(log),
        job(job),
        session(std::move(session)) {}

  /// Session events: "start" makes the learner from the manifest, "end"
  /// starts the end's grace period, "aborted" fails the job.
  void take_session_events();
  /// Glove and tracker samples of this session to the learner (kept until
  /// the session's start event came, then handed over).
  void take_samples();
  /// The attention points the learner found since the last call, to
  /// pbd-perception.
  void send_requests();
  /// pbd-perception's object reports to the learner.
  void take_reports();
  /// The attention points still without an object report, "1, 4".
  [[nodiscard]] std::string missing_list() const;

  JobStreams& s;
  const RunnerSettings& settings;
  const learning::GestureNetwork& network;
  const learning::GraspRecognizer* grasps;
  spdlog::logger& log;
  const Job& job;
  const std::string session;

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
  static constexpr auto kEndGrace = std::chrono::milliseconds(300);
  std::uint64_t late = 0;
  Clock::time_point last_data = Clock::now();
  Clock::time_point next_progress = Clock::now();
  std::string aborted;
  std::string analysis_failure;  // the first AP perception could not analyse

 private:
  void push(api::Hand hand, const api::GloveSample& sample);
  void push_tracker(api::Hand hand, const api::TrackerSample& sample);
};

void JobRun::send_requests() {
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
    log.debug("job {}: AP {} at {:.2f} s, hand {}", job.id, r.index, r.ap.stamp_s,
              api::to_string(r.ap.hand));
  }
  requests.clear();
}

void JobRun::take_reports() {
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
            object = api::object_model_from_json(nlohmann::json::parse(common::str(m.object_json)),
                                                 "object_json");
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
          log.warn("job {}: object report for an AP never asked for: {}", job.id, e.what());
        }
      });
}

void JobRun::push(api::Hand hand, const api::GloveSample& sample) {
  if (learner->finished()) {
    ++late;
    return;
  }
  latest_s = std::max(latest_s, sample.stamp_s);
  learner->push(hand, sample, requests);
}

void JobRun::push_tracker(api::Hand hand, const api::TrackerSample& sample) {
  if (learner->finished()) {
    ++late;
    return;
  }
  learner->push_tracker(hand, sample);
}

void JobRun::take_session_events() {
  s.session_reader.take_each(
      [&](const pbd_msgs_msg_dds__SessionEvent_& ev, const dds_sample_info_t& info) {
        if (!info.valid_data || common::str(ev.session) != session) return;
        const std::string kind = common::str(ev.kind);
        if (kind == "start" && !learner) {
          try {
            manifest = nlohmann::json::parse(common::str(ev.manifest_json));
            learning::SessionOptions options;
            options.latency_frames = settings.latency_frames;
            options.rough.grasp_lead_s = settings.grasp_lead_s;
            options.rough.world_to_table =
                api::pose_from_json(manifest.at("world_to_table"), "manifest.world_to_table");
            options.hand_calibration_s = settings.hand_calibration_s;
            if (manifest.contains("duration_s") && manifest.at("duration_s").is_number()) {
              duration_s = manifest.at("duration_s").get<double>();
            }
            learner.emplace(network, options, grasps);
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
}

void JobRun::take_samples() {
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
}

std::string JobRun::missing_list() const {
  std::string list;
  for (int i : learner->unanswered()) list += (list.empty() ? "" : ", ") + std::to_string(i);
  return list;
}

std::string JobRunner::request_playback(const Job& job, const std::string& session) {
  auto& s = *streams_;
  if (!s.play.wait_for_service(
          std::chrono::milliseconds(static_cast<int>(settings_.play_timeout_s * 1000)))) {
    return "pbd-devices is not running (no replier for " + std::string(common::kPlayService) + ")";
  }
  pbd_msgs_srv_dds__Play_Request_ req{};
  req.session = const_cast<char*>(session.c_str());
  req.source = const_cast<char*>(job.bundle_path.c_str());
  req.rate = job.rate;
  auto reply = s.play.call(req, seconds(settings_.play_timeout_s));
  if (!reply) {
    if (reply.error().code == common::dds::RequestErrorCode::kNoService) {
      return "pbd-devices is not running (" + reply.error().message + ")";
    }
    return "pbd-devices did not start playing: " + reply.error().message;
  }
  if (reply.value()->status != 0) {
    const std::string field = common::str(reply.value()->field);
    return "pbd-devices refused the bundle: " + common::str(reply.value()->message) +
           (field.empty() ? "" : " (field " + field + ")");
  }
  return {};
}

std::string JobRunner::stream(Job& job, JobRun& run) {
  auto& s = *streams_;
  while (!run.ended) {
    if (stop_requested()) return kStoppedDuringJob;
    s.waitset.wait(std::chrono::milliseconds(100));
    s.wake.take();
    run.take_session_events();
    run.take_samples();
    if (!run.aborted.empty()) return run.aborted;
    if (run.end_seen && Clock::now() - std::max(*run.end_seen, run.last_data) > JobRun::kEndGrace)
      run.ended = true;
    if (run.learner) {
      if (run.ended) run.learner->finish(run.requests);
      run.send_requests();
      run.take_reports();
    }
    const auto now = Clock::now();
    if (!run.learner && now - run.last_data > seconds(settings_.start_timeout_s)) {
      return "pbd-devices did not start the playback within " +
             std::to_string(static_cast<int>(settings_.start_timeout_s)) +
             " s (it plays one bundle at a time: is another one still playing?)";
    }
    if (run.learner && !run.ended && now - run.last_data > seconds(settings_.stream_timeout_s)) {
      return "no samples from pbd-devices for " +
             std::to_string(static_cast<int>(settings_.stream_timeout_s)) +
             " s: the playback stopped (is pbd-devices running?)";
    }
    if (now >= run.next_progress && run.learner) {
      const double f = run.duration_s > 0 ? std::min(1.0, run.latest_s / run.duration_s) : 0.5;
      const auto c = run.learner->counts();
      job.detail = {{"gestures", c.gestures},
                    {"attention_points", c.attention_points},
                    {"device_time_s", run.latest_s}};
      publish(job, kPlaying, 0.05 + 0.6 * f,
              "spotting gestures: " + std::to_string(c.gestures) + " so far at " +
                  std::to_string(static_cast<int>(run.latest_s)) + " s of the demonstration");
      run.next_progress = now + std::chrono::milliseconds(500);
    }
  }
  if (!run.learner) return "the playback ended without a start event";
  if (run.late > 0)
    log_->warn("job {}: {} samples came after the end of the stream and were not used", job.id,
               run.late);
  if (run.tracker_malformed > 0) {
    log_->warn(
        "job {}: {} tracker samples were malformed (non-finite value or no such hand) and dropped",
        job.id, run.tracker_malformed);
  }
  return {};
}

// Perception answers the APs one after the other, each in about a second
// (more under load, plus seconds to train an object library for a new
// rig): the wait is for the next answer, not for all of them, so that a
// long task is not cut short while perception is still at work.
//
// A perception that went away is told at once: its report writer is
// unmatched when it stops, or when its DDS lease runs out after a crash
// (2 s in deploy/dds/). report_timeout_s bounds the wait on one that is
// there but does not answer.
std::string JobRunner::await_reports(JobRun& run) {
  auto& s = *streams_;
  auto deadline = Clock::now() + seconds(settings_.report_timeout_s);
  auto perception_seen = Clock::now();  // last time its report writer was matched
  std::size_t left = run.learner->unanswered().size();
  while (left > 0 && Clock::now() < deadline) {
    if (stop_requested()) return kStoppedDuringJob;
    s.waitset.wait(std::chrono::milliseconds(100));
    s.wake.take();
    run.take_reports();
    if (const std::size_t now_left = run.learner->unanswered().size(); now_left < left) {
      left = now_left;
      deadline = Clock::now() + seconds(settings_.report_timeout_s);
    }
    if (left == 0) break;
    if (s.report_reader.matched_writers() > 0) {
      perception_seen = Clock::now();
    } else if (Clock::now() - perception_seen >
               seconds(1)) {  // not a writer between two of its lives
      if (!run.analysis_failure.empty())
        return run.analysis_failure;  // what it said before it went
      return "pbd-perception is not running: attention point(s) " + run.missing_list() +
             " were not answered";
    }
  }
  if (!run.analysis_failure.empty()) return run.analysis_failure;
  if (!run.learner->unanswered().empty()) {
    return "no object report from pbd-perception for attention point(s) " + run.missing_list() +
           " within " + std::to_string(static_cast<int>(settings_.report_timeout_s)) +
           " s of the stream's end or its last report (pbd-perception is running but "
           "did not answer)";
  }
  return {};
}

namespace {

/// The task model the run's learner built, with the demonstration's provenance and name.
api::TaskModel build_model(const Job& job, JobRun& run) {
  api::Provenance prov;
  prov.demonstration_id = job.id;
  prov.recorded_at = std::chrono::system_clock::now();
  prov.subject = run.manifest.value("subject", std::string("unknown"));
  prov.software_version = api::kVersion;
  learning::AttachReport attach;
  api::TaskModel model = run.learner->build(model_id_for(run.manifest, job.id), prov, &attach);
  if (run.manifest.contains("name") && run.manifest.at("name").is_string())
    model.name = run.manifest.at("name").get<std::string>();
  return model;
}

/// The job's detail once the model is built: counts, the task in words,
/// the attention points' notes and the grasps.
nlohmann::json model_detail(const JobRun& run, const api::TaskModel& model) {
  const auto c = run.learner->counts();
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
        {"malformed", run.tracker_malformed}}},
      {"description", learning::describe(model)}};
  nlohmann::json notes = nlohmann::json::object();
  for (const auto& [index, note] : run.report_notes) notes[std::to_string(index)] = note;
  detail["attention_point_notes"] = notes;
  detail["grasps"] = grasp_detail(*run.learner, run.grasps != nullptr);
  return detail;
}

}  // namespace

std::string JobRunner::store_model(Job& job, api::TaskModel& model) {
  try {
    auto stored = store_->put(model);
    if (!stored) return "the store refused the model: " + stored.error().message;
    job.model_id = stored.value().id;
    job.model_version = stored.value().version;
    model.version = stored.value().version;
  } catch (const api::InputError& e) {
    return std::string("the learned model is invalid: ") + e.what();
  } catch (const store::StoreFailure& e) {
    return std::string("the model store failed: ") + e.what();
  }
  return {};
}

void JobRunner::run_job(Job& job) {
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
  if (auto why = request_playback(job, session); !why.empty()) return fail(job, why);

  JobRun run(*streams_, settings_, network_, grasps_ ? &*grasps_ : nullptr, *log_, job, session);
  if (auto why = stream(job, run); !why.empty()) return fail(job, why);

  publish(job, kAnalysing, 0.7, "waiting for the object models at the attention points");
  if (auto why = await_reports(run); !why.empty()) return fail(job, why);

  publish(job, kStoring, 0.85, "building and storing the task model");
  api::TaskModel model = build_model(job, run);
  job.detail = model_detail(run, model);
  if (model.actions.empty()) return fail(job, "no hand action was recognised in the demonstration");
  if (auto why = store_model(job, model); !why.empty()) return fail(job, why);
  try {
    write_report(job, model, run.learner->requests(), run.pictures, run.report_notes);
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
