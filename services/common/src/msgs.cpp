#include "pbd/common/msgs.hpp"

#include <chrono>
#include <cmath>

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

builtin_interfaces_msg_dds__Time_ now_stamp() {
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(now).count();
  builtin_interfaces_msg_dds__Time_ t{};
  t.sec = static_cast<int32_t>(ns / 1000000000);
  t.nanosec = static_cast<uint32_t>(ns % 1000000000);
  return t;
}

void to_msg(const api::ServiceHealth& health, pbd_msgs_msg_dds__ServiceHealth_& msg) {
  // The C binding's strings are char*; Cyclone only reads them on write.
  msg.service = const_cast<char*>(health.service.c_str());
  msg.stamp = now_stamp();
  msg.state = static_cast<uint8_t>(health.state);
  msg.version = const_cast<char*>(health.version.c_str());
  msg.uptime_s = health.uptime_s;
  msg.last_error = const_cast<char*>(health.last_error.c_str());
  msg.pid = health.pid;
  msg.host = const_cast<char*>(health.host.c_str());
  msg.heartbeat_count = health.sequence;
}

void fill_header(pbd_msgs_msg_dds__StreamHeader_& header, const std::string& session,
                 std::uint64_t seq, double device_stamp_s) {
  header.session = const_cast<char*>(session.c_str());
  header.seq = seq;
  header.device_stamp_s = device_stamp_s;
  header.stamp = now_stamp();
}

namespace {

template <class V>
void put(const V& v, double* out) {
  for (Eigen::Index i = 0; i < v.size(); ++i) out[i] = v[i];
}
template <int N>
bool finite(const double (&a)[N]) {
  for (double x : a) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}
std::optional<api::Hand> hand_of(std::uint8_t b) {
  if (b > 1) return std::nullopt;
  return static_cast<api::Hand>(b);
}

}  // namespace

void to_msg(const api::GloveSample& sample, api::Hand hand, pbd_msgs_msg_dds__GloveSample_& msg) {
  msg.hand = static_cast<std::uint8_t>(hand);
  put(sample.joints, msg.joints);
  put(sample.position, msg.position);
  put(sample.euler, msg.euler);
}

std::optional<api::GloveSample> from_msg(const pbd_msgs_msg_dds__GloveSample_& msg,
                                         api::Hand& hand) {
  const auto h = hand_of(msg.hand);
  if (!h || !finite(msg.joints) || !finite(msg.position) || !finite(msg.euler) ||
      !std::isfinite(msg.header.device_stamp_s)) {
    return std::nullopt;
  }
  hand = *h;
  api::GloveSample s;
  s.stamp_s = msg.header.device_stamp_s;
  for (int i = 0; i < api::kGloveJoints; ++i) s.joints[i] = msg.joints[i];
  s.position = {msg.position[0], msg.position[1], msg.position[2]};
  s.euler = {msg.euler[0], msg.euler[1], msg.euler[2]};
  return s;
}

void to_msg(const api::TrackerSample& sample, api::Hand hand,
            pbd_msgs_msg_dds__TrackerSample_& msg) {
  msg.hand = static_cast<std::uint8_t>(hand);
  put(sample.reference_position, msg.reference_position);
  put(sample.reference_euler, msg.reference_euler);
  for (int t = 0; t < 3; ++t) put(sample.tips[static_cast<std::size_t>(t)], msg.tips + 3 * t);
}

std::optional<api::TrackerSample> from_msg(const pbd_msgs_msg_dds__TrackerSample_& msg,
                                           api::Hand& hand) {
  const auto h = hand_of(msg.hand);
  if (!h || !finite(msg.reference_position) || !finite(msg.reference_euler) || !finite(msg.tips) ||
      !std::isfinite(msg.header.device_stamp_s)) {
    return std::nullopt;
  }
  hand = *h;
  api::TrackerSample s;
  s.stamp_s = msg.header.device_stamp_s;
  s.reference_position = {msg.reference_position[0], msg.reference_position[1],
                          msg.reference_position[2]};
  s.reference_euler = {msg.reference_euler[0], msg.reference_euler[1], msg.reference_euler[2]};
  for (int t = 0; t < 3; ++t) {
    s.tips[static_cast<std::size_t>(t)] = {msg.tips[3 * t], msg.tips[3 * t + 1],
                                           msg.tips[3 * t + 2]};
  }
  return s;
}

}  // namespace pbd::common
