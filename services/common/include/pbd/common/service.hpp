#pragma once

// The lifecycle every pbd service shares: command line, config, logging, DDS
// participant, heartbeat, ping service, SIGINT/SIGTERM shutdown that drains
// work. A service's main() is one call to run_service() with a setup function
// that attaches its own work.

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include <spdlog/logger.h>

#include "pbd/api/health.hpp"
#include "pbd/common/config.hpp"
#include "pbd/common/dds.hpp"

namespace pbd::common {

/// A service cannot start (e.g. its port is in use). run_service() prints the
/// message as one line and exits with kExitStartup.
class StartupError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Process exit codes of pbd services.
enum ExitCode : int {
  kExitOk = 0,
  kExitUsage = 1,    ///< bad command line
  kExitConfig = 2,   ///< bad config file or override
  kExitDds = 3,      ///< DDS domain cannot be joined
  kExitStartup = 4,  ///< setup failed (StartupError)
  kExitRuntime = 5,  ///< unexpected error while running
};

/// What a service's setup function gets: its config, logger and participant,
/// and hooks into the service thread's waitset loop.
class ServiceContext {
 public:
  ServiceContext(std::string name, const Config& config, std::shared_ptr<spdlog::logger> log,
                 dds::Participant& participant);

  /// Short service name ("perception", ...).
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  /// Effective configuration.
  [[nodiscard]] const Config& config() const noexcept { return config_; }
  /// The service's logger.
  [[nodiscard]] spdlog::logger& log() const noexcept { return *log_; }
  /// The service's logger, shared (for components that keep it).
  [[nodiscard]] std::shared_ptr<spdlog::logger> log_ptr() const noexcept { return log_; }
  /// The process's DDS participant.
  [[nodiscard]] dds::Participant& participant() const noexcept { return participant_; }

  /// Calls `handler` on the service thread whenever `condition` triggers.
  /// `condition` must outlive run_service().
  void on_condition(const dds::Entity& condition, std::function<void()> handler);
  /// Calls `drain` once on the service thread after a stop was requested and
  /// the `stopping` state was published: finish in-flight work there.
  void on_drain(std::function<void()> drain);

  /// Reports `degraded` with `error` as last_error (thread-safe).
  void set_degraded(const std::string& error);
  /// Reports `ready` again; last_error is kept (thread-safe).
  void set_ready();
  /// Current health as the next heartbeat will carry it (thread-safe).
  [[nodiscard]] api::ServiceHealth health() const;

  /// Watches a count of events an operator should hear of that do not stop
  /// the service (replies written before their requester's reader was
  /// matched: DDS discovery slower than 5 s): whenever check_counts() finds
  /// `count()` grown, it logs a warning and puts "<what>: <count>" in
  /// last_error; the state stays as it is. `count` is called on the service
  /// thread and must stay valid until run_service() returns.
  void watch_count(std::string what, std::function<std::uint64_t()> count);
  /// Checks the watched counts (run_service() does before every heartbeat).
  void check_counts();

 private:
  friend int run_service(int, char**, const std::string&,
                         const std::function<void(ServiceContext&)>&);
  struct Handler {
    const dds::Entity* condition;
    std::function<void()> fn;
  };
  void set_state(api::ServiceState state);

  std::string name_;
  const Config& config_;
  std::shared_ptr<spdlog::logger> log_;
  dds::Participant& participant_;
  std::vector<Handler> handlers_;
  std::vector<std::function<void()>> drains_;
  struct Watch {
    std::string what;
    std::function<std::uint64_t()> count;
    std::uint64_t last = 0;
  };
  std::vector<Watch> watches_;
  mutable std::mutex mu_;
  api::ServiceHealth health_;
  std::chrono::steady_clock::time_point started_;
};

/// Runs service `name` ("perception", ...) until SIGINT or SIGTERM.
/// Command line: --config FILE (else $PBD_CONFIG, else defaults),
/// --log-format text|json, --print-config, --version, and
/// --health-check [--health-timeout S]: instead of running, asks the running
/// service `name` on the configured DDS domain whether it is healthy (see
/// probe_service()) and exits 0 (ready) or 1 (anything else), printing one
/// line; a container health check or Kubernetes exec probe. Every startup
/// failure is one line on stderr and a non-zero ExitCode; nothing throws out
/// of here.
int run_service(int argc, char** argv, const std::string& name,
                const std::function<void(ServiceContext&)>& setup);

/// Outcome of probe_service().
struct ProbeResult {
  bool healthy = false;  ///< answered its ping and its newest heartbeat says ready
  std::string message;  ///< one line: "ready", the state and last error, or why there was no answer
};

/// Asks service `name` on `participant`'s domain whether it is healthy:
/// calls its ping service ("pbd/<name>/ping") and reads its heartbeats on
/// rt/pbd/health, taking only those whose host is `host` when `host` is not
/// empty (the probe's own host name: in a container, the service beside it,
/// not a replica elsewhere). Healthy when the ping is answered and the newest
/// such heartbeat within `timeout` says "ready". Never throws for an absent
/// or unhealthy service (that is the result); throws dds::DdsError only when
/// its own DDS entities cannot be created.
ProbeResult probe_service(dds::Participant& participant, const std::string& name,
                          const std::string& host, std::chrono::milliseconds timeout);

}  // namespace pbd::common
