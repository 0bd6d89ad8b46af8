#pragma once

// Id syntax shared by the task model's validate() and the scene reader
// (private to pbd::api).

#include <cctype>
#include <cstddef>
#include <string>

namespace pbd::api::detail {

/// 1 to `max_size` characters of A-Z a-z 0-9 . _ : - (safe in a URL path,
/// a file name and a log line).
inline bool valid_id(const std::string& id, std::size_t max_size) {
  if (id.empty() || id.size() > max_size) return false;
  for (const char c : id) {
    const bool ok =
        std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == ':' || c == '-';
    if (!ok) return false;
  }
  return true;
}

}  // namespace pbd::api::detail
