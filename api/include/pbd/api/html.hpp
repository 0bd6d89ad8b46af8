#pragma once

// Text for the HTML pages pbd writes (the job report of pbd-learning, the
// plans the gateway adds to it).

#include <string>

#include "pbd/api/format.hpp"  // format_number, for the numbers on the pages

namespace pbd::api {

/// `text` with &, <, >, " and ' escaped, safe inside HTML text and quoted attributes.
[[nodiscard]] std::string html_escape(const std::string& text);

}  // namespace pbd::api
