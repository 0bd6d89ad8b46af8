#include "pbd/common/msgs.hpp"

#include <chrono>

namespace pbd::common {

std::string ping_service_name(const std::string& service) { return "pbd/" + service + "/ping"; }

std::optional<api::ServiceHealth> from_msg(const pbd_msgs_msg_dds__ServiceHealth_& msg) {
  auto state = api::service_state_from_wire(msg.state);
  if (!state) return std::nullopt;
  api::ServiceHealth h;
  h.service = msg.service != nullptr ? msg.service : "";
  h.state = *state;
  h.version = msg.version != nullptr ? msg.version : "";
  h.uptime_s = msg.uptime_s;
  h.last_error = msg.last_error != nullptr ? msg.last_error : "";
  h.pid = msg.pid;
  h.host = msg.host != nullptr ? msg.host : "";
  h.sequence = msg.heartbeat_count;
  return h;
}

void to_msg(const api::ServiceHealth& health, pbd_msgs_msg_dds__ServiceHealth_& msg) {
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(now).count();
  // The C binding's strings are char*; Cyclone only reads them on write.
  msg.service = const_cast<char*>(health.service.c_str());
  msg.stamp.sec = static_cast<int32_t>(ns / 1000000000);
  msg.stamp.nanosec = static_cast<uint32_t>(ns % 1000000000);
  msg.state = static_cast<uint8_t>(health.state);
  msg.version = const_cast<char*>(health.version.c_str());
  msg.uptime_s = health.uptime_s;
  msg.last_error = const_cast<char*>(health.last_error.c_str());
  msg.pid = health.pid;
  msg.host = const_cast<char*>(health.host.c_str());
  msg.heartbeat_count = health.sequence;
}

}  // namespace pbd::common
