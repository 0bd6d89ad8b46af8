#pragma once

// Text for the HTML pages pbd writes (the job report of pbd-learning, the
// plans the gateway adds to it).

#include <string>

namespace pbd::api {

/// `text` with &, <, >, " and ' escaped, safe inside HTML text and quoted attributes.
[[nodiscard]] std::string html_escape(const std::string& text);

/// `value` formatted by the printf conversion `format` (one double, e.g. "%.1f"),
/// for numbers in report text and SVG attributes. Output is cut at 63 characters.
[[nodiscard]] std::string format_number(const char* format, double value);

}  // namespace pbd::api
