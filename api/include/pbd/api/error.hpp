#pragma once

#include <stdexcept>
#include <string>

namespace pbd::api {

/// Thrown when input at an API boundary is invalid: a config key, a request
/// field, a message field. The message names the field and the offending value
/// so that a service can turn it into one clear line or an HTTP 400 body.
class InputError : public std::invalid_argument {
 public:
  /// @param field dotted name of the offending field, e.g. "gateway.listen_port".
  /// @param value the value as it was given (quoted as text in the message);
  ///   "" when there is none (a missing field): the message then leaves it out.
  /// @param reason what is wrong and, where possible, what would be right.
  InputError(std::string field, std::string value, const std::string& reason);

  /// Dotted name of the offending field.
  [[nodiscard]] const std::string& field() const noexcept { return field_; }
  /// The offending value as it was given.
  [[nodiscard]] const std::string& value() const noexcept { return value_; }
  /// What is wrong, without the field and the value (what() has all three:
  /// "<field> = '<value>': <reason>", or "<field>: <reason>" without a value).
  [[nodiscard]] const std::string& reason() const noexcept { return reason_; }

  /// The same error for a document read as a part of a bigger one: field()
  /// becomes `path` + "." + field() ("model" and "actions[0].hand.value" give
  /// "model.actions[0].hand.value"; an element index is joined without the
  /// dot, and the document itself, "" or "(document)", becomes `path`).
  [[nodiscard]] InputError prefixed(const std::string& path) const;

 private:
  std::string field_;
  std::string value_;
  std::string reason_;
};

}  // namespace pbd::api
