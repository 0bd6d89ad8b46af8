#pragma once

// pbd-devices' playback: sources (a bundle directory or a live simulation)
// and the player that writes a session's glove, tracker and stereo samples
// onto DDS in device-time order, one session at a time from a queue.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <spdlog/logger.h>

#include "pbd/api/image.hpp"
#include "pbd/bundle/bundle.hpp"
#include "pbd/common/dds.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/sim/demonstration/demonstration.hpp"

namespace pbd::devices {

/// An opened source: everything but the frames in memory, frames on demand.
class Source {
 public:
  virtual ~Source() = default;
  /// The manifest text published on "start".
  [[nodiscard]] virtual const std::string& manifest_json() const = 0;
  [[nodiscard]] virtual const bundle::BundleStreams& streams() const = 0;
  [[nodiscard]] virtual const std::vector<double>& frame_stamps() const = 0;
  /// Fills pair `i` (RGB), reusing the images' buffers. Throws bundle::BundleError
  /// for a frame file that turns out bad.
  virtual void frame(std::size_t i, api::ImageRgb8& left, api::ImageRgb8& right) = 0;
};

/// Opens `source`: "sim:pour:<seed>" or "sim:table:<seed>" (performed and
/// rendered on the fly, sim::simulate_demonstration, 5 fps), else a bundle
/// directory (bundle::BundleReader). Throws bundle::BundleError for a bad bundle,
/// api::InputError("source", ...) for a missing directory or a bad sim: spec.
std::unique_ptr<Source> open_source(const std::string& source);

/// One requested playback.
struct Playback {
  std::string session;
  std::string source_name;
  double rate = 1;  ///< 1 real time, 2 twice as fast, 0 as fast as the readers take it
  std::unique_ptr<Source> source;
};

/// Writes playbacks one after another on its own thread. Thread-safe.
class Player {
 public:
  /// `max_queue`: playbacks that may wait behind the running one.
  Player(const common::dds::Participant& participant, std::size_t max_queue,
         std::shared_ptr<spdlog::logger> log);
  /// Stops (as stop()).
  ~Player();
  Player(const Player&) = delete;
  Player& operator=(const Player&) = delete;

  /// Queues `p`; returns the number of playbacks ahead of it (0: it starts
  /// now), or -1 when the queue is full or the player is stopping.
  int enqueue(Playback p);
  /// Aborts the running playback and every queued one (each gets an
  /// "aborted" session event) and joins the thread. Idempotent.
  void stop();
  /// Samples written so far over all sessions (glove + tracker + stereo).
  [[nodiscard]] std::uint64_t samples_written() const;

 private:
  void run();
  void play(Playback& p);
  void session_event(const std::string& session, const char* kind, const std::string& manifest,
                     const std::string& message, std::uint64_t samples);
  // Waits until `deadline` or a stop; returns false on stop.
  bool wait_until(std::chrono::steady_clock::time_point deadline);

  std::shared_ptr<spdlog::logger> log_;
  std::size_t max_queue_;
  common::dds::Topic<pbd_msgs_msg_dds__GloveSample_> glove_topic_;
  common::dds::Topic<pbd_msgs_msg_dds__TrackerSample_> tracker_topic_;
  common::dds::Topic<pbd_msgs_msg_dds__StereoFrame_> stereo_topic_;
  common::dds::Topic<pbd_msgs_msg_dds__SessionEvent_> session_topic_;
  common::dds::Writer<pbd_msgs_msg_dds__GloveSample_> glove_;
  common::dds::Writer<pbd_msgs_msg_dds__TrackerSample_> tracker_;
  common::dds::Writer<pbd_msgs_msg_dds__StereoFrame_> stereo_;
  common::dds::Writer<pbd_msgs_msg_dds__SessionEvent_> session_;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Playback> queue_;
  bool busy_ = false;
  std::atomic<bool> stopping_{false};  // set under mu_ (for cv_), read without it per sample
  std::atomic<std::uint64_t> samples_{0};
  std::thread thread_;
};

}  // namespace pbd::devices
