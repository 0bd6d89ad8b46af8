#pragma once

// The gateway's HTTP/JSON server: pbd's one network API (api/openapi.yaml,
// docs/gateway.md). Kept apart from gateway_node.cpp so that no DDS header meets
// httplib's: what it needs from the other services comes in as Backends
// (functions and boards that gateway_node.cpp fills from DDS).

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include <spdlog/logger.h>
#include <nlohmann/json.hpp>

#include "auth.hpp"
#include "board.hpp"

namespace pbd::gateway {

/// Settings of the HTTP server (keys gateway.*, store.url and jobs.dir in
/// docs/configuration.md).
struct HttpSettings {
  std::string address = "127.0.0.1";       ///< address to bind
  int port = 8080;                         ///< TCP port
  std::size_t body_limit_bytes = 1 << 20;  ///< larger JSON request bodies get HTTP 413
  /// Larger demonstration uploads (POST /v1/demonstrations) get HTTP 413.
  std::size_t upload_limit_bytes = std::size_t{1} << 30;
  int threads = 16;  ///< worker threads (an event stream holds one while open)
  std::filesystem::path jobs_dir = "pbd-jobs";         ///< <jobs_dir>/<job id>/ per job
  std::string store_url = "sqlite:pbd-models.db";      ///< model store the model routes read
  std::chrono::milliseconds start_job_timeout{10000};  ///< wait for pbd-learning's start_job reply
  std::chrono::milliseconds plan_timeout{120000};      ///< wait for pbd-motion's plan_task reply
  double job_rate = 0.0;  ///< default playback rate of a job (0: as fast as possible)
};

/// Produces the body of GET /v1/health (schema HealthReport).
using HealthSource = std::function<nlohmann::json()>;

/// How a call to another service over DDS ended.
struct CallOutcome {
  enum class Kind {
    kOk,           ///< status 0; `body` holds the reply's JSON text, if any
    kRejected,     ///< status 1: bad request; `message` and `field` say why
    kInternal,     ///< status 2 (or unknown): the service failed
    kUnavailable,  ///< no replier matched: the service is not running
    kTimeout,      ///< no reply in time
  };
  Kind kind = Kind::kOk;
  std::string message;
  std::string field;
  std::string body;
};

/// The job hand-off to pbd-learning (pbd/learning/start_job).
struct StartJobArgs {
  std::string job_id;
  std::filesystem::path bundle_path;  ///< the unpacked bundle directory
  std::filesystem::path job_dir;      ///< <jobs.dir>/<job id>
  double rate = 0.0;                  ///< playback speed: 1 real time, 0 as fast as possible
};

/// What the HTTP layer needs from the rest of pbd; gateway_node.cpp provides it.
struct Backends {
  HealthSource health;
  /// Calls pbd/learning/start_job, waiting at most `timeout`.
  std::function<CallOutcome(const StartJobArgs&, std::chrono::milliseconds timeout)> start_job;
  /// Calls pbd/motion/plan_task with a new plan id and the TaskRequest
  /// JSON, waiting at most `timeout`; `body` of a success is plan_json.
  std::function<CallOutcome(const std::string& plan_id, const std::string& request_json,
                            std::chrono::milliseconds timeout)>
      plan_task;
  /// Latest Job document per job id (schema Job without `links`).
  Board* jobs = nullptr;
  /// Latest PlanResource per plan id (schema PlanResource without `links`).
  Board* plans = nullptr;
  /// Key "current": {"scene": SceneDescription, "revision", "received_at"}.
  Board* scene = nullptr;
};

/// JSON error body: {"error": {"code", "message", "field"}} (schema Error).
nlohmann::json error_body(const std::string& code, const std::string& message,
                          const std::string& field = "");

/// Job states after which a job changes no more.
[[nodiscard]] bool is_terminal_job_state(const std::string& state);

/// The HTTP server, serving on its own threads between start() and stop().
class HttpApi {
 public:
  /// Takes the settings, the token set (TokenSet::disabled() for no
  /// authentication) and the back ends (their boards must outlive this).
  HttpApi(HttpSettings settings, TokenSet tokens, Backends backends,
          std::shared_ptr<spdlog::logger> log);
  ~HttpApi();
  HttpApi(const HttpApi&) = delete;
  HttpApi& operator=(const HttpApi&) = delete;

  /// Binds the address and starts serving. Throws common::StartupError naming
  /// the address and the config key if it cannot bind (port in use, ...).
  void start();
  /// Ends open event streams, stops accepting, finishes requests in flight,
  /// joins the threads.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::gateway
