#include "board.hpp"

#include <algorithm>

namespace pbd::gateway {

void Board::put(const std::string& key, nlohmann::json doc) {
  {
    std::lock_guard lock(mu_);
    auto& e = entries_[key];
    e.doc = std::move(doc);
    ++e.revision;
    e.order = ++puts_;
    changes_.fetch_add(1, std::memory_order_release);
    if (entries_.size() > capacity_) {
      auto oldest = std::min_element(
          entries_.begin(), entries_.end(),
          [](const auto& a, const auto& b) { return a.second.order < b.second.order; });
      entries_.erase(oldest);
    }
  }
  cv_.notify_all();
}

void Board::erase(const std::string& key) {
  {
    std::lock_guard lock(mu_);
    entries_.erase(key);
    changes_.fetch_add(1, std::memory_order_release);
  }
  cv_.notify_all();
}

std::optional<Revision> Board::get(const std::string& key) const {
  std::lock_guard lock(mu_);
  const auto it = entries_.find(key);
  if (it == entries_.end()) return std::nullopt;
  return Revision{it->second.doc, it->second.revision};
}

std::optional<Revision> Board::wait_newer(const std::string& key, std::uint64_t seen,
                                          std::chrono::milliseconds timeout) const {
  std::unique_lock lock(mu_);
  std::optional<Revision> out;
  cv_.wait_for(lock, timeout, [&] {
    if (closed_) return true;
    const auto it = entries_.find(key);
    if (it == entries_.end()) return true;
    if (it->second.revision > seen) {
      out = Revision{it->second.doc, it->second.revision};
      return true;
    }
    return false;
  });
  return out;
}

std::vector<nlohmann::json> Board::all() const {
  std::lock_guard lock(mu_);
  std::vector<nlohmann::json> out;
  out.reserve(entries_.size());
  for (const auto& [k, e] : entries_) out.push_back(e.doc);
  return out;
}

void Board::close() {
  {
    std::lock_guard lock(mu_);
    closed_ = true;
  }
  cv_.notify_all();
}

bool Board::closed() const {
  std::lock_guard lock(mu_);
  return closed_;
}

}  // namespace pbd::gateway
