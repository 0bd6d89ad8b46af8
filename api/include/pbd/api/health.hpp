#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

namespace pbd::api {

/// Lifecycle state a service reports on its health topic
/// (`rt/pbd/health`, see docs/ARCHITECTURE.md). The numeric values are the
/// wire values of `pbd_msgs::msg::ServiceHealth::state`.
enum class ServiceState : std::uint8_t {
  kStarting = 0,  ///< process is up, not yet serving
  kReady = 1,     ///< serving normally
  kDegraded = 2,  ///< serving, but something failed (see last_error)
  kStopping = 3,  ///< draining work after SIGINT/SIGTERM
};

/// Lower-case name of a state ("starting", "ready", "degraded", "stopping").
[[nodiscard]] std::string_view to_string(ServiceState state) noexcept;

/// Parses a wire value; std::nullopt for a value no state has.
[[nodiscard]] std::optional<ServiceState> service_state_from_wire(std::uint8_t wire) noexcept;

/// One heartbeat of one service, as published on the health topic.
struct ServiceHealth {
  std::string service;  ///< short service name, e.g. "perception"
  ServiceState state = ServiceState::kStarting;
  std::string version;         ///< pbd version of the process, "major.minor.patch"
  double uptime_s = 0.0;       ///< seconds since the process started
  std::string last_error;      ///< last error the service reported; empty if none
  std::int32_t pid = 0;        ///< process id on its host
  std::string host;            ///< host name the process runs on
  std::uint64_t sequence = 0;  ///< heartbeat counter, starts at 0 for each process
};

/// What the gateway knows of one service at one instant.
struct ServiceStatus {
  std::string service;                    ///< short service name
  bool up = false;                        ///< heartbeat seen within the down threshold
  std::optional<ServiceHealth> last;      ///< last heartbeat; nullopt if never seen
  std::optional<double> heartbeat_age_s;  ///< seconds since `last` arrived; nullopt if never seen
};

/// JSON form of a status as served by `GET /v1/health` (schema `ServiceStatus`
/// in api/openapi.yaml).
[[nodiscard]] nlohmann::json to_json(const ServiceStatus& status);

}  // namespace pbd::api
