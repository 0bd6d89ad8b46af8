#include "player.hpp"

#include <charconv>
#include <cmath>
#include <filesystem>

#include "pbd/api/error.hpp"
#include "pbd/sim/demonstration/demonstration.hpp"

namespace pbd::devices {

namespace dds = common::dds;

namespace {

class BundleSource final : public Source {
 public:
  explicit BundleSource(const std::string& dir) : reader_(dir) {
    for (std::size_t i = 0; i < reader_.frame_count(); ++i)
      stamps_.push_back(reader_.frame_stamp(i));
  }
  const std::string& manifest_json() const override { return reader_.manifest().json; }
  const bundle::BundleStreams& streams() const override { return reader_.streams(); }
  const std::vector<double>& frame_stamps() const override { return stamps_; }
  void frame(std::size_t i, api::ImageRgb8& left, api::ImageRgb8& right) override {
    reader_.read_frame(i, left, right);
  }

 private:
  bundle::BundleReader reader_;
  std::vector<double> stamps_;
};

class SimSource final : public Source {
 public:
  SimSource(const std::string& task, std::uint64_t seed)
      : renderer_(sim::simulate_demonstration(task, seed), options(seed, task)),
        streams_(renderer_.streams()) {
    for (std::size_t i = 0; i < renderer_.frame_count(); ++i)
      stamps_.push_back(renderer_.frame_stamp(i));
    const std::string name = "live " + task + ", seed " + std::to_string(seed);
    manifest_ = bundle::bundle_manifest_json(
        renderer_.info(name, task == "pour" ? "pour" : "table_setting"), streams_, stamps_);
  }
  const std::string& manifest_json() const override { return manifest_; }
  const bundle::BundleStreams& streams() const override { return streams_; }
  const std::vector<double>& frame_stamps() const override { return stamps_; }
  void frame(std::size_t i, api::ImageRgb8& left, api::ImageRgb8& right) override {
    renderer_.render(i, frame_);
    left.width = frame_.left.width, left.height = frame_.left.height, left.channels = 3;
    left.data.assign(frame_.left.data.begin(), frame_.left.data.end());  // same size: no allocation
    right.width = frame_.right.width, right.height = frame_.right.height, right.channels = 3;
    right.data.assign(frame_.right.data.begin(), frame_.right.data.end());
  }

 private:
  static sim::DemonstrationRenderOptions options(std::uint64_t seed, const std::string& task) {
    sim::DemonstrationRenderOptions o;  // the bundled demonstrations' settings (data/README.md)
    o.noise_seed = seed * 1000;
    o.tracker_seed = seed;
    if (task != "pour") o.camera_pose = sim::wide_camera_pose();
    return o;
  }
  sim::DemonstrationRenderer renderer_;
  bundle::BundleStreams streams_;
  std::vector<double> stamps_;
  std::string manifest_;
  sim::StereoFrame frame_;
};

}  // namespace

std::unique_ptr<Source> open_source(const std::string& source) {
  if (source.rfind("sim:", 0) == 0) {
    const auto colon = source.find(':', 4);
    const std::string task =
        source.substr(4, colon == std::string::npos ? std::string::npos : colon - 4);
    if ((task != "pour" && task != "table") || colon == std::string::npos) {
      throw api::InputError("source", source,
                            "a live simulation is sim:pour:<seed> or sim:table:<seed>");
    }
    const std::string seed_text = source.substr(colon + 1);
    std::uint64_t seed = 0;
    const auto r = std::from_chars(seed_text.data(), seed_text.data() + seed_text.size(), seed);
    if (seed_text.empty() || r.ec != std::errc() || r.ptr != seed_text.data() + seed_text.size()) {
      throw api::InputError("source", source, "the seed must be a non-negative integer");
    }
    return std::make_unique<SimSource>(task, seed);
  }
  std::error_code ec;
  if (source.empty() || !std::filesystem::is_directory(source, ec)) {
    throw api::InputError("source", source,
                          "no such bundle directory (or sim:pour:<seed>, sim:table:<seed>)");
  }
  return std::make_unique<BundleSource>(source);
}

Player::Player(const dds::Participant& participant, std::size_t max_queue,
               std::shared_ptr<spdlog::logger> log)
    : log_(std::move(log)),
      max_queue_(max_queue),
      glove_topic_(participant, common::kGloveTopic),
      tracker_topic_(participant, common::kTrackerTopic),
      stereo_topic_(participant, common::kStereoTopic),
      session_topic_(participant, common::kSessionTopic),
      glove_(participant, glove_topic_, dds::Qos::sensor_replay()),
      tracker_(participant, tracker_topic_, dds::Qos::sensor_replay()),
      stereo_(participant, stereo_topic_, dds::Qos::sensor_replay()),
      session_(participant, session_topic_, dds::Qos::command()),
      thread_([this] { run(); }) {}

Player::~Player() { stop(); }

int Player::enqueue(Playback p) {
  std::lock_guard<std::mutex> lock(mu_);
  if (stopping_ || queue_.size() >= max_queue_ + (busy_ ? 0 : 1)) return -1;
  const int ahead = static_cast<int>(queue_.size()) + (busy_ ? 1 : 0);
  queue_.push_back(std::move(p));
  cv_.notify_all();
  return ahead;
}

void Player::stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
    cv_.notify_all();
  }
  if (thread_.joinable()) thread_.join();
}

std::uint64_t Player::samples_written() const { return samples_.load(); }

bool Player::wait_until(std::chrono::steady_clock::time_point deadline) {
  std::unique_lock<std::mutex> lock(mu_);
  return !cv_.wait_until(lock, deadline, [this] { return stopping_.load(); });
}

void Player::session_event(const std::string& session, const char* kind,
                           const std::string& manifest, const std::string& message,
                           std::uint64_t samples) {
  pbd_msgs_msg_dds__SessionEvent_ ev{};
  ev.session = const_cast<char*>(session.c_str());
  ev.kind = const_cast<char*>(kind);
  ev.manifest_json = const_cast<char*>(manifest.c_str());
  ev.message = const_cast<char*>(message.c_str());
  ev.samples = samples;
  session_.write(ev);
}

void Player::run() {
  for (;;) {
    Playback p;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [this] { return stopping_.load() || !queue_.empty(); });
      if (stopping_) break;
      p = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
    }
    play(p);
    std::lock_guard<std::mutex> lock(mu_);
    busy_ = false;
  }
  // Playbacks that never started are told so too: their requesters wait.
  std::deque<Playback> left;
  {
    std::lock_guard<std::mutex> lock(mu_);
    left.swap(queue_);
  }
  for (const auto& p : left) {
    try {
      session_event(p.session, "aborted", "", "pbd-devices stopped before the playback started", 0);
    } catch (const std::exception& e) {
      log_->warn("session {}: cannot write aborted: {}", p.session, e.what());
    }
  }
}

void Player::play(Playback& p) {
  Source& src = *p.source;
  std::uint64_t written = 0;
  try {
    const std::vector<bundle::PlaybackItem> order =
        bundle::playback_order(src.streams(), src.frame_stamps());
    session_event(p.session, "start", src.manifest_json(), "", 0);
    log_->info("session {}: playing {} ({} samples, rate {})", p.session, p.source_name,
               order.size(), p.rate);
    const auto& st = src.streams();
    std::array<std::uint64_t, 3> seq{};
    pbd_msgs_msg_dds__GloveSample_ glove{};
    pbd_msgs_msg_dds__TrackerSample_ tracker{};
    pbd_msgs_msg_dds__StereoFrame_ stereo{};
    api::ImageRgb8 left, right;
    char encoding[] = "rgb8";
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& item : order) {
      if (p.rate > 0) {
        const auto due = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                  std::chrono::duration<double>(item.stamp_s / p.rate));
        if (!wait_until(due)) throw std::runtime_error("pbd-devices stopping");
      } else if (stopping_.load()) {
        throw std::runtime_error("pbd-devices stopping");
      }
      const auto k = static_cast<std::size_t>(item.kind);
      switch (item.kind) {
        case bundle::PlaybackKind::kGlove:
          common::to_msg(st.glove[static_cast<std::size_t>(item.hand)][item.index], item.hand,
                         glove);
          common::fill_header(glove.header, p.session, seq[k]++, item.stamp_s);
          glove_.write(glove);
          break;
        case bundle::PlaybackKind::kTracker:
          common::to_msg((*st.tracker)[static_cast<std::size_t>(item.hand)][item.index], item.hand,
                         tracker);
          common::fill_header(tracker.header, p.session, seq[k]++, item.stamp_s);
          tracker_.write(tracker);
          break;
        case bundle::PlaybackKind::kStereo:
          src.frame(item.index, left, right);
          common::fill_header(stereo.header, p.session, seq[k]++, item.stamp_s);
          stereo.width = static_cast<std::uint32_t>(left.width);
          stereo.height = static_cast<std::uint32_t>(left.height);
          stereo.encoding = encoding;
          stereo.left._buffer = left.data.data();
          stereo.left._length = stereo.left._maximum = static_cast<std::uint32_t>(left.data.size());
          stereo.left._release = false;
          stereo.right._buffer = right.data.data();
          stereo.right._length = stereo.right._maximum =
              static_cast<std::uint32_t>(right.data.size());
          stereo.right._release = false;
          stereo_.write(stereo);
          break;
      }
      ++written;
      samples_.fetch_add(1);
    }
    session_event(p.session, "end", "", "", written);
    log_->info("session {}: end, {} samples", p.session, written);
  } catch (const std::exception& e) {
    // A frame file gone bad, a reader that stopped taking (DDS timeout) or a stop.
    log_->warn("session {}: aborted after {} samples: {}", p.session, written, e.what());
    try {
      session_event(p.session, "aborted", "", e.what(), written);
    } catch (const std::exception& e2) {
      log_->error("session {}: cannot write aborted: {}", p.session, e2.what());
    }
  }
}

}  // namespace pbd::devices
