#pragma once

#include <chrono>
#include <map>
#include <string>
#include <vector>

#include "pbd/api/health.hpp"

namespace pbd::common {

/// What the gateway knows of every service's heartbeats. Plain data, no DDS:
/// the gateway feeds it samples and asks for a snapshot. Not thread-safe.
class HealthTable {
 public:
  using Clock = std::chrono::steady_clock;

  /// @param expected   services always listed, even before their first heartbeat.
  /// @param down_after a service whose newest heartbeat is older is down.
  HealthTable(std::vector<std::string> expected, Clock::duration down_after);

  /// Records a heartbeat received at `now`.
  void update(const api::ServiceHealth& health, Clock::time_point now);
  /// Records that `service` has no live writer any more (it stopped cleanly
  /// or its liveliness lease ran out): it is down from now on, until its next
  /// heartbeat.
  void mark_gone(const std::string& service);

  /// Status of every known service at `now`, sorted by name.
  [[nodiscard]] std::vector<api::ServiceStatus> snapshot(Clock::time_point now) const;

 private:
  struct Entry {
    api::ServiceHealth last;
    Clock::time_point received;
    bool seen = false;
    bool gone = false;
  };
  std::map<std::string, Entry> entries_;
  Clock::duration down_after_;
};

}  // namespace pbd::common
