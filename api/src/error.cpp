#include "pbd/api/error.hpp"

#include <utility>

namespace pbd::api {

namespace {

// An empty value is a field that was not given: "x = '': missing" said
// nothing the reason does not.
std::string message(const std::string& field, const std::string& value, const std::string& reason) {
  return value.empty() ? field + ": " + reason : field + " = '" + value + "': " + reason;
}

}  // namespace

InputError::InputError(std::string field, std::string value, const std::string& reason)
    : std::invalid_argument(message(field, value, reason)),
      field_(std::move(field)),
      value_(std::move(value)),
      reason_(reason) {}

InputError InputError::prefixed(const std::string& path) const {
  if (path.empty()) return *this;
  std::string field = path;
  if (!field_.empty() && field_ != "(document)") field += (field_[0] == '[' ? "" : ".") + field_;
  return {std::move(field), value_, reason_};
}

}  // namespace pbd::api
