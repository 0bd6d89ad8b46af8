#include "pbd/api/error.hpp"

#include <utility>

namespace pbd::api {

InputError::InputError(std::string field, std::string value, const std::string& reason)
    : std::invalid_argument(field + " = '" + value + "': " + reason),
      field_(std::move(field)),
      value_(std::move(value)) {}

}  // namespace pbd::api
