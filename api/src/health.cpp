#include "pbd/api/health.hpp"

#include <nlohmann/json.hpp>

namespace pbd::api {

std::string_view to_string(ServiceState state) noexcept {
  switch (state) {
    case ServiceState::kStarting:
      return "starting";
    case ServiceState::kReady:
      return "ready";
    case ServiceState::kDegraded:
      return "degraded";
    case ServiceState::kStopping:
      return "stopping";
  }
  return "unknown";
}

std::optional<ServiceState> service_state_from_wire(std::uint8_t wire) noexcept {
  if (wire > static_cast<std::uint8_t>(ServiceState::kStopping)) return std::nullopt;
  return static_cast<ServiceState>(wire);
}

nlohmann::json to_json(const ServiceStatus& status) {
  nlohmann::json j;
  j["name"] = status.service;
  j["up"] = status.up;
  if (status.last) {
    // A service whose heartbeat stopped keeps its last reported state in
    // `state`; `up` says whether that report is still current.
    j["state"] = status.up ? std::string(to_string(status.last->state)) : std::string("down");
    j["reported_state"] = std::string(to_string(status.last->state));
    j["version"] = status.last->version;
    j["uptime_s"] = status.last->uptime_s;
    j["last_error"] = status.last->last_error;
    j["pid"] = status.last->pid;
    j["host"] = status.last->host;
    j["heartbeat_age_s"] = *status.heartbeat_age_s;
  } else {
    j["state"] = "down";
    j["reported_state"] = nullptr;
    j["heartbeat_age_s"] = nullptr;
  }
  return j;
}

}  // namespace pbd::api
