#pragma once

// A learning job as pbd-learning keeps it: its request, its state, and the
// record on disk (<job_dir>/job.json) that lets a restarted pbd-learning
// take up the jobs it had not finished. No DDS here.

#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace pbd::learning_service {

/// Job states, as JobStatus_.state carries them.
inline constexpr const char* kQueued = "queued";
inline constexpr const char* kPlaying = "playing";
inline constexpr const char* kAnalysing = "analysing";
inline constexpr const char* kStoring = "storing";
inline constexpr const char* kSucceeded = "succeeded";
inline constexpr const char* kFailed = "failed";

/// True for succeeded and failed.
[[nodiscard]] bool terminal(const std::string& state);

/// One job.
struct Job {
  std::string id;           ///< [A-Za-z0-9_.-], 1-64 characters
  std::string bundle_path;  ///< bundle directory (or "sim:<task>:<seed>")
  std::string job_dir;      ///< report, pictures and job.json go here
  double rate = 0;          ///< playback speed, 0 = as fast as possible
  int attempts = 0;         ///< runs started (a restart of pbd-learning adds one)
  std::string state = kQueued;
  double progress = 0;  ///< 0..1
  std::string stage;    ///< what is being done, for people
  std::string message;  ///< why it failed
  std::string model_id;
  int model_version = 0;
  nlohmann::json detail = nlohmann::json::object();  ///< counts and the task in words
};

/// A job id the services accept: 1-64 characters of [A-Za-z0-9_.-].
[[nodiscard]] bool valid_job_id(const std::string& id);

/// Writes <job_dir>/job.json atomically (temporary file renamed over it).
/// Throws std::runtime_error naming the file when it cannot be written.
void save_record(const Job& job);
/// Reads a record written by save_record; nullopt if the file is missing
/// or does not parse (a foreign or half-copied directory).
[[nodiscard]] std::optional<Job> load_record(const std::filesystem::path& file);

}  // namespace pbd::learning_service
