#include "pbd/common/health_table.hpp"

namespace pbd::common {

HealthTable::HealthTable(std::vector<std::string> expected, Clock::duration down_after)
    : down_after_(down_after) {
  for (auto& name : expected) entries_[std::move(name)];
}

void HealthTable::update(const api::ServiceHealth& health, Clock::time_point now) {
  Entry& e = entries_[health.service];
  e.last = health;
  e.received = now;
  e.seen = true;
  e.gone = false;
}

void HealthTable::mark_gone(const std::string& service) {
  auto it = entries_.find(service);
  if (it != entries_.end()) it->second.gone = true;
}

std::vector<api::ServiceStatus> HealthTable::snapshot(Clock::time_point now) const {
  std::vector<api::ServiceStatus> out;
  out.reserve(entries_.size());
  for (const auto& [name, e] : entries_) {
    api::ServiceStatus s;
    s.service = name;
    if (e.seen) {
      const auto age = now - e.received;
      s.last = e.last;
      s.heartbeat_age_s = std::chrono::duration<double>(age).count();
      s.up = !e.gone && age <= down_after_ && e.last.state != api::ServiceState::kStopping;
    }
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace pbd::common
