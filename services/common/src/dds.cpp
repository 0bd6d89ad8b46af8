#include "pbd/common/dds.hpp"

#include <string>

namespace pbd::common::dds {

namespace {
// Reliable writers block at most this long when a reader's queue is full
// before write() fails with DDS_RETCODE_TIMEOUT: long enough for a slow
// reader to catch up, short enough that a service never hangs on one.
constexpr dds_duration_t kMaxBlocking = DDS_MSECS(200);
}  // namespace

DdsError::DdsError(const std::string& what_failed, dds_return_t code)
    : std::runtime_error(what_failed + ": " + dds_strretcode(code)), code_(code) {}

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
    : Entity(check(dds_create_participant(domain, nullptr, nullptr),
                   "cannot join DDS domain " + std::to_string(domain) +
                       " (check PBD_DDS_DOMAIN / dds.domain and CYCLONEDDS_URI)")),
      domain_(domain) {}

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
