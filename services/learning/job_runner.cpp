#include "job_runner.hpp"

// The queue and the worker thread's life; one job's run is job_steps.cpp.

#include <algorithm>
#include <filesystem>

#include "job_streams.hpp"

namespace pbd::learning_service {

namespace dds = common::dds;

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
      streams_(std::make_unique<JobStreams>(participant)) {}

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

bool JobRunner::stop_requested() {
  std::lock_guard lock(mu_);
  return stopping_;
}

}  // namespace pbd::learning_service
