#include "perception_node.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "frame_ring.hpp"
#include "object_library.hpp"
#include "pbd/api/json_reader.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/api/scene.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/perception/attention/attention.hpp"
#include "pbd/perception/objects/pictures.hpp"
#include "pbd/perception/stereo/calibration.hpp"
#include "pbd/perception/tracking/scene_tracker.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::perception_service {
namespace {

using Clock = std::chrono::steady_clock;

// Key of a rig in the library cache: its values to 1e-6 (pixels, m), so
// that a rig read back from a manifest finds the one trained at startup.
std::string rig_key(const api::StereoRig& rig) {
  const auto& c = rig.left;
  const Eigen::Matrix4d a = rig.table_from_left.matrix(), b = rig.left_from_right.matrix();
  std::string key = std::to_string(c.width) + "x" + std::to_string(c.height);
  char buf[32];
  auto add = [&](double v) {
    std::snprintf(buf, sizeof buf, " %.6f", v + 0.0);
    key += buf;
  };
  for (double v : {c.fx, c.fy, c.cx, c.cy, rig.right.fx, rig.right.fy, rig.right.cx, rig.right.cy})
    add(v);
  for (int i = 0; i < 12; ++i) add(a(i / 4, i % 4)), add(b(i / 4, i % 4));
  return key;
}

struct Session {
  std::string id;
  std::optional<api::StereoRig> rig;  // none: no usable calibration
  std::string rig_key;                // its JSON, keys the library cache
  std::string calibration_error;
  std::unique_ptr<FrameRing> ring;
  bool ended = false;
  std::uint64_t started = 0;  // order of start
  std::uint64_t bad_frames = 0;
};

/// A stereo pair copied out of a session's ring for an attention point.
struct ApFrame {
  api::ImageRgb8 left, right;
  double stamp = 0;
  std::uint64_t seq = 0;
};

struct ApJob {
  std::string session;
  std::uint32_t index = 0;
  double stamp_s = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  std::string job_dir;
  Clock::time_point received;
  /// The frame just before stamp_s and older ones, newest first, copied out
  /// of the ring as soon as they are known (pinned), so that the ring may
  /// overwrite them while earlier APs are analysed; empty until then.
  std::vector<ApFrame> frames;
};

struct Report {
  std::string session;
  std::uint32_t index = 0;
  std::int32_t status = 0;
  std::string message;
  std::string object_json;
  std::vector<std::string> pictures;
};

}  // namespace

struct PerceptionNode::Impl {
  explicit Impl(common::ServiceContext& c)
      : ctx(c),
        log(c.log_ptr()),
        ring_s(c.config().get_double("perception.ring_buffer_s")),
        frame_rate_hz(c.config().get_double("perception.frame_rate_hz")),
        ring_max_mb(c.config().get_double("perception.ring_buffer_max_mb")),
        ap_wait_s(c.config().get_double("perception.ap_wait_s")),
        scene_period_s(c.config().get_double("perception.scene_period_s")),
        max_sessions(static_cast<std::size_t>(c.config().get_int("perception.max_sessions"))),
        ap_frames(static_cast<std::size_t>(c.config().get_int("perception.ap_frames"))),
        octomap_path(c.config().get_string("perception.octomap_path")),
        session_topic(c.participant(), common::kSessionTopic),
        stereo_topic(c.participant(), common::kStereoTopic),
        attention_topic(c.participant(), common::kAttentionTopic),
        report_topic(c.participant(), common::kObjectReportTopic),
        scene_topic(c.participant(), common::kSceneTopic),
        session_reader(c.participant(), session_topic, common::dds::Qos::command()),
        stereo_reader(c.participant(), stereo_topic, common::dds::Qos::sensor_replay()),
        attention_reader(c.participant(), attention_topic, common::dds::Qos::command()),
        report_writer(c.participant(), report_topic, common::dds::Qos::command()),
        scene_writer(c.participant(), scene_topic, common::dds::Qos::state()),
        session_cond(session_reader),
        stereo_cond(stereo_reader),
        attention_cond(attention_reader) {
    try {
      catalog = api::load_object_catalog(api::default_object_catalog_path());
    } catch (const api::InputError& e) {
      throw common::StartupError(std::string("object catalogue: ") + e.what());
    }
    if (!octomap_path.empty()) octomap_path = std::filesystem::absolute(octomap_path).string();
    // The head rig's object library is trained before the service says it
    // is ready (seconds): an attention point of the first job must not wait
    // behind it, past learning.report_timeout_s. Other rigs train on first use.
    try {
      (void)library_for(sim::head_stereo_rig(280, 200), rig_key(sim::head_stereo_rig(280, 200)));
    } catch (const std::exception& e) {
      throw common::StartupError(std::string("object library: ") + e.what());
    }
    ctx.on_condition(session_cond, [this] { take_sessions(); });
    ctx.on_condition(stereo_cond, [this] { take_frames(); });
    ctx.on_condition(attention_cond, [this] { take_attention(); });
    worker = std::thread([this] { work(); });
  }

  // ------------------------------------------------------------ DDS thread

  void take_sessions() {
    session_reader.take_each(
        [&](const pbd_msgs_msg_dds__SessionEvent_& m, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          const std::string id = common::str(m.session), kind = common::str(m.kind);
          if (kind == "start") {
            start_session(id, common::str(m.manifest_json));
          } else if (kind == "end" || kind == "aborted") {
            std::lock_guard lock(mu);
            if (auto it = sessions.find(id); it != sessions.end()) it->second.ended = true;
            log->info("session {} {}", id, kind);
            cv.notify_all();
          }
        });
  }

  void start_session(const std::string& id, const std::string& manifest) {
    Session s;
    s.id = id;
    try {
      const auto j = api::parse_json(manifest, "manifest");
      const api::JsonReader in(j, "manifest");
      const api::JsonReader calibration = in.at("calibration");
      s.rig = api::stereo_rig_from_json(calibration.raw(), calibration.path());
      s.rig_key = rig_key(*s.rig);
      // The manifest's stereo rate sizes the ring when it has one (docs/bundle.md:
      // devices.stereo_fps); a manifest without one, or with a bad one, gets
      // perception.frame_rate_hz: the calibration is what a session needs.
      double fps = frame_rate_hz;
      try {
        if (const auto devices = in.find("devices"))
          fps = std::min(120.0, devices->get_or("stereo_fps", fps, [](const api::JsonReader& v) {
            return v.positive();
          }));
      } catch (const api::InputError& e) {
        log->warn("session {}: {}; the ring is sized for {} Hz", id, e.what(), fps);
      }
      const double slot_bytes = 2.0 * 3.0 * s.rig->left.width * s.rig->left.height;
      const auto by_time = static_cast<std::size_t>(std::ceil(ring_s * fps)) + 1;
      const auto by_memory =
          static_cast<std::size_t>(std::max(1.0, std::floor(ring_max_mb * 1048576.0 / slot_bytes)));
      const std::size_t slots = std::min(by_time, by_memory);
      s.ring = std::make_unique<FrameRing>(s.rig->left.width, s.rig->left.height, slots);
      log->info(
          "session {} started: {}x{} frames, ring of {} slots ({:.1f} s at {:.1f} Hz{}, {:.1f} MB)",
          id, s.rig->left.width, s.rig->left.height, slots, ring_s, fps,
          by_memory < by_time ? ", capped by perception.ring_buffer_max_mb" : "",
          s.ring->bytes() / 1048576.0);
    } catch (const std::exception& e) {  // api::InputError, or FrameRing's
      s.rig.reset();
      s.ring.reset();
      s.calibration_error = e.what();
      log->error("session {}: no usable calibration in the manifest: {}", id, e.what());
      ctx.set_degraded("session " + id + ": no usable calibration: " + e.what());
      ctx.set_ready();
    }
    std::lock_guard lock(mu);
    s.started = ++session_counter;
    sessions[id] = std::move(s);
    // Keep at most max_sessions buffers: drop the oldest ended ones first, then the oldest.
    while (sessions.size() > max_sessions) {
      auto victim = sessions.end();
      for (auto it = sessions.begin(); it != sessions.end(); ++it) {
        if (it->first == id) continue;
        const bool better = victim == sessions.end() ||
                            (it->second.ended && !victim->second.ended) ||
                            (it->second.ended == victim->second.ended &&
                             it->second.started < victim->second.started);
        if (better) victim = it;
      }
      if (victim == sessions.end()) break;
      log->info("session {}: frame buffer released", victim->first);
      sessions.erase(victim);
    }
    current_session = id;
    cv.notify_all();
  }

  void take_frames() {
    stereo_reader.take_each([&](const pbd_msgs_msg_dds__StereoFrame_& m,
                                const dds_sample_info_t& info) {
      if (!info.valid_data) return;
      const std::string_view id =
          m.header.session != nullptr ? std::string_view(m.header.session) : std::string_view();
      std::lock_guard lock(mu);
      auto it = sessions.find(id);
      if (it == sessions.end() || !it->second.ring) {
        if (unknown_session_frames++ % 100 == 0) {
          log->warn("frame seq {} of session '{}' dropped: {} ({} such frames so far)",
                    m.header.seq, id,
                    it == sessions.end() ? "no session start seen" : "session has no calibration",
                    unknown_session_frames);
        }
        return;
      }
      Session& s = it->second;
      const auto w = static_cast<std::uint32_t>(s.ring->width()),
                 h = static_cast<std::uint32_t>(s.ring->height());
      const std::size_t bytes = static_cast<std::size_t>(w) * h * 3;
      std::string why;
      if (m.width != w || m.height != h) {
        why = "size " + std::to_string(m.width) + "x" + std::to_string(m.height) +
              " differs from the calibration's " + std::to_string(w) + "x" + std::to_string(h);
      } else if (common::str(m.encoding) != "rgb8") {
        why = "encoding '" + common::str(m.encoding) + "' is not rgb8";
      } else if (m.left._length != bytes || m.right._length != bytes) {
        why = "left/right hold " + std::to_string(m.left._length) + "/" +
              std::to_string(m.right._length) + " bytes, expected " + std::to_string(bytes);
      } else if (!std::isfinite(m.header.device_stamp_s)) {
        why = "device_stamp_s is not finite";
      }
      if (!why.empty()) {
        ++s.bad_frames;
        ++bad_frames;
        const std::string msg = "bad frame: session " + std::string(id) + " seq " +
                                std::to_string(m.header.seq) + ": " + why +
                                " (bad frames: " + std::to_string(bad_frames) + ")";
        log->warn("{}", msg);
        // last_error carries the count; the service stays ready.
        ctx.set_degraded(msg);
        ctx.set_ready();
        return;
      }
      s.ring->push(m.header.device_stamp_s, m.header.seq, m.left._buffer, m.right._buffer);
      // A frame after an AP's time: the AP's frames are all here now.
      for (auto& ap : aps) {
        if (ap.frames.empty() && ap.session == id) (void)pin(ap, s, false);
      }
      cv.notify_all();
    });
  }

  void take_attention() {
    attention_reader.take_each(
        [&](const pbd_msgs_msg_dds__AttentionPointEvent_& m, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          ApJob j;
          j.session = common::str(m.session);
          j.index = m.index;
          j.stamp_s = m.stamp_s;
          j.position = Eigen::Vector3d(m.position[0], m.position[1], m.position[2]);
          j.job_dir = common::str(m.job_dir);
          j.received = Clock::now();
          log->info("attention point {} of session {} ({}, t = {:.3f} s, at {:.3f} {:.3f} {:.3f})",
                    j.index, j.session, common::str(m.kind), j.stamp_s, j.position.x(),
                    j.position.y(), j.position.z());
          std::lock_guard lock(mu);
          if (auto it = sessions.find(j.session); it != sessions.end() && it->second.ring)
            (void)pin(j, it->second, false);
          aps.push_back(std::move(j));
          cv.notify_all();
        });
  }

  // --------------------------------------------------------------- worker

  void publish(const Report& r) {
    pbd_msgs_msg_dds__ObjectReport_ msg{};
    msg.session = const_cast<char*>(r.session.c_str());
    msg.index = r.index;
    msg.status = r.status;
    msg.message = const_cast<char*>(r.message.c_str());
    msg.object_json = const_cast<char*>(r.object_json.c_str());
    std::vector<char*> pics;
    for (const auto& p : r.pictures) pics.push_back(const_cast<char*>(p.c_str()));
    msg.pictures._length = msg.pictures._maximum = static_cast<std::uint32_t>(pics.size());
    msg.pictures._buffer = pics.empty() ? nullptr : pics.data();
    msg.pictures._release = false;
    report_writer.write(msg);
    log->info("object report {} of session {}: status {} {}", r.index, r.session, r.status,
              r.message);
  }

  const perception::ObjectLibrary& library_for(const api::StereoRig& rig, const std::string& key) {
    auto it = libraries.find(key);
    if (it != libraries.end()) return it->second;
    const auto t0 = Clock::now();
    auto lib = render_object_library(rig, catalog);
    log->info("object library for a {}x{} rig: {} training views, {} labels, trained in {:.2f} s",
              rig.left.width, rig.left.height, lib.views, lib.recogniser.models().size(),
              std::chrono::duration<double>(Clock::now() - t0).count());
    return libraries.emplace(key, std::move(lib)).first->second;
  }

  perception::AttentionAnalyser& analyser_for(const api::StereoRig& rig, const std::string& key) {
    auto it = analysers.find(key);
    if (it != analysers.end()) return it->second;
    return analysers
        .emplace(key, perception::AttentionAnalyser(rig, catalog, library_for(rig, key)))
        .first->second;
  }

  // Under `lock`: is `j` ready to answer (its frames pinned or here, gone,
  // or waited long enough)? Fills `report` when it is to be answered without
  // analysis, else pins its frames (j.frames) and gives the session's rig.
  enum class Ready { kWait, kAnswer, kAnalyse };
  Ready check(ApJob& j, Report& report, api::StereoRig& rig, std::string& rig_key) {
    report = Report{j.session, j.index, 2, "", "", {}};
    auto it = sessions.find(j.session);
    if (it == sessions.end()) {
      report.message = "frames not available: unknown session '" + j.session + "'";
      return Ready::kAnswer;
    }
    Session& s = it->second;
    if (!s.rig) {
      report.message =
          "frames not available: session has no usable calibration (" + s.calibration_error + ")";
      return Ready::kAnswer;
    }
    rig = *s.rig;
    rig_key = s.rig_key;
    if (!j.frames.empty()) return Ready::kAnalyse;
    std::size_t index = 0;
    const auto found = s.ring->find(j.stamp_s, index);
    const bool waited =
        std::chrono::duration<double>(Clock::now() - j.received).count() >= ap_wait_s;
    switch (found) {
      case FrameRing::Lookup::kEvicted:
        report.message =
            "frames not available: the frames before t = " + std::to_string(j.stamp_s) +
            " s were evicted (overwritten) from the buffer of " +
            std::to_string(s.ring->capacity()) +
            " frames (perception.ring_buffer_s x perception.frame_rate_hz)";
        return Ready::kAnswer;
      case FrameRing::Lookup::kNone:
        // Frames come in device-time order: with later frames here, the one before will not come.
        if (s.ended || waited || s.ring->size() > 0) {
          report.message =
              "frames not available: no frame at or before t = " + std::to_string(j.stamp_s) + " s";
          return Ready::kAnswer;
        }
        return Ready::kWait;
      case FrameRing::Lookup::kNotYet:
        if (!s.ended && !waited) return Ready::kWait;
        (void)pin(j, s, true);  // settle for the newest frame before stamp_s
        break;
      case FrameRing::Lookup::kFound:
        (void)pin(j, s, false);
        break;
    }
    return Ready::kAnalyse;
  }

  // Under the lock: copies the frame just before `j`'s time and up to
  // ap_frames - 1 older ones out of `s`'s ring into j.frames (at a low frame
  // rate the last one may already show the hand on the object). Only once
  // the frame before is known to be the last one before stamp_s: a later
  // frame is here, or `settle` (the session ended or the wait ran out).
  // Returns whether j.frames is filled.
  bool pin(ApJob& j, const Session& s, bool settle) {
    if (!j.frames.empty()) return true;
    std::size_t index = 0;
    const auto found = s.ring->find(j.stamp_s, index);
    if (found != FrameRing::Lookup::kFound && !(settle && found == FrameRing::Lookup::kNotYet))
      return false;
    j.frames.reserve(ap_frames);
    for (std::size_t k = 0; k < ap_frames; ++k) {
      if (k > 0) {
        std::size_t older = 0;
        if (s.ring->find(std::nextafter(s.ring->stamp(index), -1e300), older) !=
            FrameRing::Lookup::kFound)
          break;
        index = older;
      }
      ApFrame& f = j.frames.emplace_back();
      s.ring->copy(index, f.left, f.right);
      f.stamp = s.ring->stamp(index);
      f.seq = s.ring->seq(index);
    }
    return true;
  }

  // Analyses the copied frames, newest first, and keeps the best answer: a
  // recognised label nearest its stored model, else the newest frame's.
  void analyse(const ApJob& j, const api::StereoRig& rig, const std::string& rig_key) {
    Report rep{j.session, j.index, 3, "", "", {}};
    if (j.frames.empty()) {  // check() pins before it says kAnalyse
      rep.status = 2;
      rep.message = "frames not available: none pinned for t = " + std::to_string(j.stamp_s) + " s";
      publish(rep);
      return;
    }
    try {
      auto& analyser = analyser_for(rig, rig_key);
      const auto t0 = Clock::now();
      const double max_d = std::max(1e-12, analyser.library().recogniser.options().max_distance);
      std::optional<perception::AttentionResult> best;
      std::size_t best_k = 0;
      double best_score = std::numeric_limits<double>::infinity();
      std::optional<perception::AttentionError> first_error;
      for (std::size_t k = 0; k < j.frames.size(); ++k) {
        auto r = analyser.analyse(j.frames[k].left, j.frames[k].right, j.position);
        if (!r) {
          if (!first_error) first_error = r.error();
          continue;
        }
        const auto& res = r.value();
        const bool known = res.model.label != perception::kUnknownLabel;
        const double score =
            (known ? 0.0 : 1e6) +
            (res.recognition.ranked.empty() ? 1e3 : res.recognition.ranked[0].distance / max_d);
        if (!best || score < best_score)
          best = std::move(r).value(), best_k = k, best_score = score;
      }
      const double ms = 1000 * std::chrono::duration<double>(Clock::now() - t0).count();
      if (!best) {
        rep.status =
            first_error && first_error->kind == perception::AttentionFailure::kNoObject ? 1 : 3;
        rep.message = (first_error ? first_error->message : std::string("no frame")) +
                      " (frame seq " + std::to_string(j.frames[0].seq) + ")";
      } else {
        auto& res = *best;
        const auto& f = j.frames[best_k];
        res.model.id = "ap-" + std::to_string(j.index);
        rep.status = 0;
        rep.object_json = api::to_json(res.model).dump();
        char buf[240];
        std::snprintf(
            buf, sizeof buf,
            "%s at (%.3f, %.3f, %.3f) m, frame seq %llu at t = %.3f s (best of %zu), %.0f ms",
            res.model.label.c_str(), res.position.x(), res.position.y(), res.position.z(),
            static_cast<unsigned long long>(f.seq), f.stamp, j.frames.size(), ms);
        rep.message = buf;
        // Why this label: the nearest stored colour models and the best-fitting template.
        const auto& ranked = res.recognition.ranked;
        std::string why = "; colour:";
        for (std::size_t r = 0; r < std::min<std::size_t>(3, ranked.size()); ++r) {
          std::snprintf(buf, sizeof buf, " %s %.3g", ranked[r].label.c_str(), ranked[r].distance);
          why += buf;
        }
        std::snprintf(buf, sizeof buf, " (limit %.3g); shape: %s", max_d,
                      res.model.shape_templates.empty()
                          ? "-"
                          : res.model.shape_templates[res.best_shape].c_str());
        rep.message += why + buf;
        if (!j.job_dir.empty()) {
          const std::string sub = "ap-" + std::to_string(j.index);
          const auto pics = analyser.write_pictures(
              res, f.left, (std::filesystem::path(j.job_dir) / sub).string());
          for (const auto& name : pics.files) rep.pictures.push_back(sub + "/" + name);
          // The table's octomap as it stands when this AP is analysed (the
          // scene worker runs on this thread, so the map is not changing).
          // A picture that cannot be written costs the picture, not the AP.
          if (tracker && tracker->frames_ok() > 0) {
            try {
              perception::write_image(
                  perception::octomap_picture(tracker->map(), 3),
                  (std::filesystem::path(j.job_dir) / sub / "octomap.png").string());
              rep.pictures.push_back(sub + "/octomap.png");
            } catch (const std::exception& e) {
              log->warn("session {} AP {}: octomap picture: {}", j.session, j.index, e.what());
            }
          }
        }
      }
    } catch (const std::exception& e) {
      rep.status = 3;
      rep.message = std::string("analysis error: ") + e.what();
    }
    publish(rep);
  }

  void update_scene(const api::StereoRig& rig, const std::string& rig_key, double stamp) {
    try {
      if (!tracker || tracker_key != rig_key) {
        tracker =
            std::make_unique<perception::SceneTracker>(rig, catalog, library_for(rig, rig_key));
        tracker_key = rig_key;
      }
      auto r = tracker->update(scene_left, scene_right, stamp);
      if (!r) {
        log->warn("unusable frame for the scene: session {} t = {:.3f} s: {} (unusable frames: {})",
                  scene_session_worker, stamp, r.error().message, ++unusable_frames);
        return;
      }
      if (!octomap_path.empty()) tracker->save_map(octomap_path);
      api::SceneDescription scene = tracker->scene();
      scene.revision = ++scene_revision;
      const std::string json = api::to_json(scene).dump();
      pbd_msgs_msg_dds__SceneState_ msg{};
      msg.scene_json = const_cast<char*>(json.c_str());
      msg.revision = scene.revision;
      scene_writer.write(msg);
      log->debug("scene revision {} at t = {:.3f} s: {} objects", scene.revision, stamp,
                 scene.objects.size());
    } catch (const std::exception& e) {
      log->error("scene update at t = {:.3f} s: {}", stamp, e.what());
    }
  }

  void work() {
    std::unique_lock lock(mu);
    while (!stopping) {
      // 0. A new session's first scene comes before its attention points, so
      // that the octomap their pictures show has seen the session.
      if (scene_session != current_session && update_scene_if_due(lock)) continue;
      // 1. An attention point that can be answered now.
      bool did = false;
      for (auto it = aps.begin(); it != aps.end(); ++it) {
        Report rep;
        api::StereoRig rig;
        std::string key;
        const Ready ready = check(*it, rep, rig, key);
        if (ready == Ready::kWait) continue;
        const ApJob job = std::move(*it);
        aps.erase(it);
        lock.unlock();
        if (ready == Ready::kAnswer)
          publish(rep);
        else
          analyse(job, rig, key);
        lock.lock();
        did = true;
        break;
      }
      if (did) continue;
      // 2. The scene, from the newest frame of the current session.
      if (update_scene_if_due(lock)) continue;
      cv.wait_for(lock, std::chrono::milliseconds(50));
    }
  }

  /// Updates the scene from the current session's newest frame when one is
  /// due (every scene_period_s of device time, or first in a session);
  /// called and returns with `lock` held, unlocked while updating.
  bool update_scene_if_due(std::unique_lock<std::mutex>& lock) {
    const auto it = sessions.find(current_session);
    if (it == sessions.end() || !it->second.ring) return false;
    std::size_t index = 0;
    if (!it->second.ring->newest(index)) return false;
    const double stamp = it->second.ring->stamp(index);
    const bool due = !scene_stamp || it->first != scene_session ||
                     stamp >= *scene_stamp + scene_period_s || stamp < *scene_stamp;
    if (!due) return false;
    it->second.ring->copy(index, scene_left, scene_right);
    const api::StereoRig rig = *it->second.rig;
    const std::string key = it->second.rig_key;
    scene_stamp = stamp;
    scene_session = it->first;
    scene_session_worker = it->first;
    lock.unlock();
    update_scene(rig, key, stamp);
    lock.lock();
    return true;
  }

  void stop() {
    {
      std::lock_guard lock(mu);
      if (stopping) return;
      stopping = true;
      cv.notify_all();
    }
    if (worker.joinable()) worker.join();
  }

  common::ServiceContext& ctx;
  std::shared_ptr<spdlog::logger> log;
  double ring_s, frame_rate_hz, ring_max_mb, ap_wait_s, scene_period_s;
  std::size_t max_sessions;
  std::size_t ap_frames;
  std::string octomap_path;
  api::ObjectCatalog catalog;

  common::dds::Topic<pbd_msgs_msg_dds__SessionEvent_> session_topic;
  common::dds::Topic<pbd_msgs_msg_dds__StereoFrame_> stereo_topic;
  common::dds::Topic<pbd_msgs_msg_dds__AttentionPointEvent_> attention_topic;
  common::dds::Topic<pbd_msgs_msg_dds__ObjectReport_> report_topic;
  common::dds::Topic<pbd_msgs_msg_dds__SceneState_> scene_topic;
  common::dds::Reader<pbd_msgs_msg_dds__SessionEvent_> session_reader;
  common::dds::Reader<pbd_msgs_msg_dds__StereoFrame_> stereo_reader;
  common::dds::Reader<pbd_msgs_msg_dds__AttentionPointEvent_> attention_reader;
  common::dds::Writer<pbd_msgs_msg_dds__ObjectReport_> report_writer;
  common::dds::Writer<pbd_msgs_msg_dds__SceneState_> scene_writer;
  common::dds::ReadCondition session_cond, stereo_cond, attention_cond;

  // Shared between the DDS thread and the worker, under mu.
  std::mutex mu;
  std::condition_variable cv;
  std::map<std::string, Session, std::less<>>
      sessions;  // transparent: frames look up without a string
  std::string current_session;
  std::uint64_t session_counter = 0, bad_frames = 0, unknown_session_frames = 0;
  std::deque<ApJob> aps;
  bool stopping = false;
  std::optional<double> scene_stamp;
  std::string scene_session;

  // Worker only.
  std::map<std::string, perception::ObjectLibrary> libraries;
  std::map<std::string, perception::AttentionAnalyser> analysers;
  std::unique_ptr<perception::SceneTracker> tracker;
  std::string tracker_key;
  std::uint64_t scene_revision = 0;
  std::uint64_t unusable_frames =
      0;  // frames the scene tracker could not use (no disparity, no table)
  std::string scene_session_worker;
  api::ImageRgb8 scene_left, scene_right;
  std::thread worker;
};

PerceptionNode::PerceptionNode(common::ServiceContext& ctx) : impl_(std::make_unique<Impl>(ctx)) {}
PerceptionNode::~PerceptionNode() { stop(); }
void PerceptionNode::stop() {
  if (impl_) impl_->stop();
}

}  // namespace pbd::perception_service
