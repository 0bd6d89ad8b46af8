#include "pbd/api/format.hpp"

#include <cstdio>

namespace pbd::api {

std::string format_number(const char* format, double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, value);
  return buf;
}

}  // namespace pbd::api
