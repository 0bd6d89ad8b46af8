#pragma once

// pbd-learning's worker: runs the queued jobs one after the other on its own
// thread (the service thread keeps answering start_job and beating), each by
// having pbd-devices play the bundle, spotting gestures online, recognising
// each grasp's robot grasp from the fingertip tracker, asking
// pbd-perception for the object at each attention point, and storing the
// task model. Progress goes out on rt/pbd/jobs and into <job_dir>/job.json.

#include <chrono>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include <spdlog/logger.h>

#include "job.hpp"
#include "pbd/api/task_model.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"
#include "pbd/learning/gestures/spotter.hpp"
#include "pbd/learning/grasps/grasp.hpp"
#include "pbd/store/model_store.hpp"

namespace pbd::learning_service {

struct JobStreams;
struct JobRun;

/// Settings (keys learning.* in docs/configuration.md).
struct RunnerSettings {
  int latency_frames = 30;    ///< spotter decision lag, frames
  double grasp_lead_s = 1.5;  ///< APs this long before each grasp, s
  double hand_calibration_s =
      1.0;  ///< open-hand start of each tracker stream calibrating the hand size, s
  double stream_timeout_s = 5;  ///< no sample for this long while playing: the job fails
  double start_timeout_s =
      60;  ///< the session must start within this (playbacks queue in pbd-devices)
  /// Wait this long after the stream, and after each object report, for a
  /// running perception's next one, s (a perception that is gone fails the job at once).
  double report_timeout_s = 30;
  double play_timeout_s = 10;  ///< pbd-devices must start playing within this
  int max_attempts = 3;        ///< runs of one job across restarts
  std::size_t max_queue = 16;  ///< queued jobs beyond this are refused
};

/// The worker. Create after the participant; destroy before it.
class JobRunner {
 public:
  /// `grasps`: the grasp recogniser for the tracker stream (nullopt: no
  /// robot grasps are learned; tracker samples are drained).
  JobRunner(common::dds::Participant& participant, std::shared_ptr<spdlog::logger> log,
            learning::SpotterModel spotter, std::optional<learning::GraspRecognizer> grasps,
            std::unique_ptr<store::ModelStore> store, RunnerSettings settings);
  ~JobRunner();
  JobRunner(const JobRunner&) = delete;
  JobRunner& operator=(const JobRunner&) = delete;
  JobRunner(JobRunner&&) = delete;
  JobRunner& operator=(JobRunner&&) = delete;

  /// Queues `job` (state queued, record written, status published). Returns
  /// an empty string, or why it was refused (queue full, id already known)
  /// with the field it is about in `field`. Thread-safe.
  std::string submit(Job job, std::string& field);

  /// Re-queues the unfinished jobs recorded under `jobs_dir` (a previous
  /// process stopped or was killed in the middle); those that ran
  /// max_attempts times are marked failed. Call before start().
  void recover(const std::filesystem::path& jobs_dir);

  /// Starts the worker thread.
  void start();
  /// Stops the worker: a running job is marked failed ("pbd-learning
  /// stopped"), and recover() takes it up again at the next start.
  void stop();

 private:
  void run();
  /// Runs one job to succeeded or failed (job_steps.cpp): the steps below
  /// in turn; the first that fails the job ends it.
  void run_job(Job& job);
  void publish(Job& job, const std::string& state, double progress, const std::string& stage);
  void fail(Job& job, const std::string& message);
  /// stop() was called.
  [[nodiscard]] bool stop_requested();

  // The steps of run_job (job_steps.cpp). Each returns why the job fails,
  // or an empty string to go on.

  /// Asks pbd-devices to play the job's bundle as `session`.
  [[nodiscard]] std::string request_playback(const Job& job, const std::string& session);
  /// Takes the session's samples until its end: spots gestures online and
  /// sends an attention point to pbd-perception at each grasp to come.
  [[nodiscard]] std::string stream(Job& job, JobRun& run);
  /// Waits for pbd-perception's object report at every attention point.
  [[nodiscard]] std::string await_reports(JobRun& run);
  /// Stores the task model built from the run; sets the job's model.
  [[nodiscard]] std::string store_model(Job& job, api::TaskModel& model);

  common::dds::Participant& participant_;
  std::shared_ptr<spdlog::logger> log_;
  learning::GestureNetwork network_;
  std::optional<learning::GraspRecognizer> grasps_;
  std::unique_ptr<store::ModelStore> store_;
  RunnerSettings settings_;
  std::unique_ptr<JobStreams> streams_;

  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Job> queue_;
  std::set<std::string> known_;  // ids queued or running in this process
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace pbd::learning_service
