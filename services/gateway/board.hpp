#pragma once

// What the gateway knows of other services' state, as JSON documents keyed
// by id (a job id, a plan id, "current" for the scene): the latest document
// of each key and a revision number per key, so that a server-sent event
// stream can wait for the next change. Filled by gateway_node.cpp from the DDS
// topics (and by the HTTP layer for what it starts itself), read by the
// HTTP handlers. Thread-safe. No DDS or HTTP header here.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace pbd::gateway {

/// A document and its revision (1 for the first put of a key, +1 per put).
struct Revision {
  nlohmann::json doc;
  std::uint64_t revision = 0;
};

/// Latest JSON document per key; bounded: the oldest keys go beyond `capacity`.
class Board {
 public:
  /// Keeps at most `capacity` keys (the least recently put go first).
  explicit Board(std::size_t capacity = 10000) : capacity_(capacity) {}

  /// Stores `doc` as the latest of `key` and wakes waiters.
  void put(const std::string& key, nlohmann::json doc);
  /// Forgets `key` (e.g. a job whose start was refused) and wakes waiters.
  void erase(const std::string& key);
  /// The latest document of `key`, or nullopt.
  [[nodiscard]] std::optional<Revision> get(const std::string& key) const;
  /// Waits up to `timeout` for a revision of `key` newer than `seen`;
  /// returns it, or nullopt on timeout, when the key is absent, or after close().
  [[nodiscard]] std::optional<Revision> wait_newer(const std::string& key, std::uint64_t seen,
                                                   std::chrono::milliseconds timeout) const;
  /// Every document (for counts by state in /metrics).
  [[nodiscard]] std::vector<nlohmann::json> all() const;
  /// Wakes every waiter for good (shutdown): wait_newer() returns at once.
  void close();
  /// True after close().
  [[nodiscard]] bool closed() const;
  /// Puts and erases so far: a reader that saw a document (get) and then
  /// reads this sees the count of that put or later. The model routes use
  /// it as a change token of what the job board has told clients.
  [[nodiscard]] std::uint64_t changes() const noexcept {
    return changes_.load(std::memory_order_acquire);
  }

 private:
  struct Entry {
    nlohmann::json doc;
    std::uint64_t revision = 0;
    std::uint64_t order = 0;  ///< put counter, for eviction
  };
  std::size_t capacity_;
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  std::map<std::string, Entry> entries_;
  std::uint64_t puts_ = 0;
  std::atomic<std::uint64_t> changes_{0};  ///< moved under mu_, read without it
  bool closed_ = false;
};

}  // namespace pbd::gateway
