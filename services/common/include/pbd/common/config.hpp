#pragma once

// Service configuration: one YAML file shared by all pbd services, with an
// environment override for every key. Keys are documented in
// docs/configuration.md; `pbd-<service> --print-config` prints the effective
// values.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pbd/api/error.hpp"

namespace pbd::common {

/// A config file or override is unusable. `field()` is the dotted key (or
/// "config" for the file itself), `value()` what was given.
class ConfigError : public api::InputError {
 public:
  using api::InputError::InputError;
};

/// Kind of value a key holds.
enum class ConfigType { kInt, kDouble, kString };

/// One known configuration key.
struct ConfigKey {
  std::string key;            ///< dotted name, e.g. "gateway.listen_port"
  ConfigType type;            ///< value kind
  std::string default_value;  ///< default, as text
  std::string doc;            ///< one-line description with units
  double min = 0;             ///< inclusive bounds for numbers (ignored for strings)
  double max = 0;
  std::vector<std::string> choices;  ///< allowed values for strings; empty = any
};

/// Every key any pbd service understands (unknown keys are errors).
const std::vector<ConfigKey>& config_keys();

/// Environment variable that overrides `key`: "PBD_" + upper-case key with
/// dots as underscores ("gateway.listen_port" -> "PBD_GATEWAY_LISTEN_PORT").
std::string env_name(std::string_view key);

/// Looks an environment variable up; returns nullopt if unset. Injected so
/// that tests need not touch the process environment.
using EnvLookup = std::function<std::optional<std::string>(const std::string&)>;
/// EnvLookup over the process environment.
EnvLookup process_env();

/// Effective configuration: defaults, then the file, then the environment.
class Config {
 public:
  /// Loads `file` (if given) and applies overrides from `env`. Throws
  /// ConfigError for a missing or unreadable file, malformed YAML, an unknown
  /// key, a value of the wrong type or out of range; the message names the
  /// key, the value and the file.
  static Config load(const std::optional<std::filesystem::path>& file, const EnvLookup& env);

  /// Integer value of `key` (must be a kInt key).
  [[nodiscard]] std::int64_t get_int(std::string_view key) const;
  /// Number value of `key` (kDouble or kInt key).
  [[nodiscard]] double get_double(std::string_view key) const;
  /// Text value of `key`.
  [[nodiscard]] const std::string& get_string(std::string_view key) const;
  /// Effective values with where each came from ("default", file path, or env
  /// variable), for --print-config.
  [[nodiscard]] std::string describe() const;

 private:
  struct Value {
    std::string text;
    std::string source;
  };
  const Value& find(std::string_view key, ConfigType want) const;
  std::map<std::string, Value, std::less<>> values_;
};

}  // namespace pbd::common
