#pragma once

// The idlc-generated C types of api/idl/, registered with the DDS wrapper, and
// conversions between them and pbd::api types.

#include <string>

#include "builtin_interfaces/msg/Time.h"
#include "pbd/api/health.hpp"
#include "pbd/common/dds.hpp"
#include "pbd_msgs/msg/RequestHeader.h"
#include "pbd_msgs/msg/ServiceHealth.h"
#include "pbd_msgs/srv/Ping.h"

PBD_DDS_TOPIC_TYPE(pbd_msgs_msg_dds__ServiceHealth_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_srv_dds__Ping_Request_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_srv_dds__Ping_Response_);

namespace pbd::common {

/// Topic every service publishes its heartbeat on.
inline constexpr const char* kHealthTopic = "rt/pbd/health";

/// Ping service name of a service: "pbd/<service>/ping".
std::string ping_service_name(const std::string& service);

/// Converts a received heartbeat; nullopt if its state byte is not a known
/// state (a newer peer, or corruption).
std::optional<api::ServiceHealth> from_msg(const pbd_msgs_msg_dds__ServiceHealth_& msg);

/// Fills `msg` from `health` for writing. `msg` points into `health`'s
/// strings, so `health` must outlive the write.
void to_msg(const api::ServiceHealth& health, pbd_msgs_msg_dds__ServiceHealth_& msg);

}  // namespace pbd::common
