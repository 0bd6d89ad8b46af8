#pragma once

// Numbers as text, for messages and pages people read.

#include <string>

namespace pbd::api {

/// `value` formatted by the printf conversion `format` (one double, e.g.
/// "%.1f", "%g"), for numbers in error messages, report text and SVG
/// attributes. Output is cut at 63 characters.
[[nodiscard]] std::string format_number(const char* format, double value);

}  // namespace pbd::api
