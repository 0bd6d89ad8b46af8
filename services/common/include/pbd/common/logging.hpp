#pragma once

#include <memory>
#include <string>

#include <spdlog/logger.h>

namespace pbd::common {

/// Creates the logger of a service, writing to stderr.
/// @param name   logger name, e.g. "pbd-gateway".
/// @param format "text" (spdlog's readable lines) or "json" (one JSON object a
///               line with ts, level, logger, msg: for log collectors).
/// @param level  spdlog level name ("info", "debug", ...).
/// Throws ConfigError for an unknown format or level.
std::shared_ptr<spdlog::logger> make_logger(const std::string& name, const std::string& format,
                                            const std::string& level);

}  // namespace pbd::common
