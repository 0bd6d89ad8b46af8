#include "pbd/common/dds.hpp"

#include <cstdio>
#include <mutex>
#include <string>

namespace pbd::common::dds {

namespace {
// Reliable writers block at most this long when a reader's queue is full
// before write() fails with DDS_RETCODE_TIMEOUT: long enough for a slow
// reader to catch up, short enough that a service never hangs on one.
constexpr dds_duration_t kMaxBlocking = DDS_MSECS(200);
std::mutex g_log_mu;
std::function<void(std::uint32_t, const std::string&)> g_log_sink;
thread_local std::string t_last_cyclone_error;

void cyclone_log(void*, const dds_log_data_t* d) {
  // `message` excludes Cyclone's header (time, domain, thread name).
  std::string msg(d->message, d->size);
  while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
  if ((d->priority & (DDS_LC_ERROR | DDS_LC_FATAL)) != 0) t_last_cyclone_error = msg;
  std::lock_guard lock(g_log_mu);
  if (g_log_sink) {
    g_log_sink(d->priority, msg);
  } else {
    std::fprintf(stderr, "cyclonedds: %s\n", msg.c_str());
  }
}

void install_log_sink_once() {
  static std::once_flag once;
  std::call_once(once, [] { dds_set_log_sink(&cyclone_log, nullptr); });
}

// Creates the participant with Cyclone's error captured for the message.
dds_entity_t create_participant(std::uint32_t domain) {
  install_log_sink_once();
  t_last_cyclone_error.clear();
  const dds_entity_t p = dds_create_participant(domain, nullptr, nullptr);
  if (p < 0) {
    std::string what = "cannot join DDS domain " + std::to_string(domain);
    if (!t_last_cyclone_error.empty()) what += " (" + t_last_cyclone_error + ")";
    throw DdsError(what + "; check dds.domain / PBD_DDS_DOMAIN and CYCLONEDDS_URI", p);
  }
  return p;
}

}  // namespace

void set_cyclone_log_sink(std::function<void(std::uint32_t, const std::string&)> sink) {
  install_log_sink_once();
  std::lock_guard lock(g_log_mu);
  g_log_sink = std::move(sink);
}

DdsError::DdsError(const std::string& what_failed, dds_return_t code)
    : std::runtime_error(what_failed + " [cyclone: " + dds_strretcode(code) + "]"), code_(code) {}

dds_entity_t check(dds_entity_t rc, const std::string& what_failed) {
  if (rc < 0) throw DdsError(what_failed, rc);
  return rc;
}

Qos::Qos() : qos_(dds_create_qos()) {}

Qos Qos::sensor_stream(std::int32_t depth) {
  Qos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, depth);
  dds_qset_durability(q.get(), DDS_DURABILITY_VOLATILE);
  return q;
}

Qos Qos::sensor_replay() {
  Qos q;
  // Keep-all on both sides: a writer faster than its slowest reader blocks
  // (up to max-blocking-time) instead of dropping, which is the flow control
  // that playing a recording as fast as possible needs.
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(30));
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_durability(q.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_resource_limits(q.get(), 256, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  return q;
}

Qos Qos::command(std::int32_t depth) {
  Qos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, kMaxBlocking);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, depth);
  dds_qset_durability(q.get(), DDS_DURABILITY_VOLATILE);
  return q;
}

Qos Qos::state() {
  Qos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, kMaxBlocking);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_durability(q.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
  return q;
}

Qos Qos::liveliness(std::chrono::milliseconds lease) {
  Qos q = state();
  dds_qset_liveliness(q.get(), DDS_LIVELINESS_AUTOMATIC, DDS_MSECS(lease.count()));
  return q;
}

Participant::Participant(std::uint32_t domain)
    : Entity(create_participant(domain)), domain_(domain) {}

ReadCondition::ReadCondition(const Entity& reader, std::uint32_t mask)
    : Entity(check(dds_create_readcondition(reader.handle(), mask), "create read condition")) {}

GuardCondition::GuardCondition(const Participant& participant)
    : Entity(check(dds_create_guardcondition(participant.handle()), "create guard condition")) {}

void GuardCondition::trigger() const { check(dds_set_guardcondition(handle(), true), "set guard"); }

bool GuardCondition::take() const {
  bool was = false;
  check(dds_take_guardcondition(handle(), &was), "take guard");
  return was;
}

WaitSet::WaitSet(const Participant& participant)
    : Entity(check(dds_create_waitset(participant.handle()), "create waitset")) {}

void WaitSet::attach(const Entity& condition, dds_attach_t token) const {
  check(dds_waitset_attach(handle(), condition.handle(), token), "attach to waitset");
}

void WaitSet::detach(const Entity& condition) const {
  check(dds_waitset_detach(handle(), condition.handle()), "detach from waitset");
}

std::span<const dds_attach_t> WaitSet::wait(std::chrono::nanoseconds timeout) {
  const dds_duration_t t = timeout.count() < 0 ? 0 : static_cast<dds_duration_t>(timeout.count());
  const dds_return_t n = dds_waitset_wait(handle(), triggered_.data(), triggered_.size(), t);
  if (n < 0) throw DdsError("wait on waitset", n);
  return {triggered_.data(), std::min(static_cast<std::size_t>(n), triggered_.size())};
}

}  // namespace pbd::common::dds
