#pragma once

// The one reader of JSON input in pbd: every codec, model file, manifest and
// request is read field by field through a JsonReader, so that a bad value
// is always an api::InputError whose field() is its JSON path
// ("actions[2].hand.value": dotted keys, [i] for array elements,
// "(document)" for the document itself) and whose message says what was
// expected. Services turn that into an HTTP 400 body or a reply's `field`;
// modules with a typed error of their own (bundle::BundleError,
// learning::ModelFormatError, ...) convert it at their boundary.
//
// A reader checks shape and type and the ranges a caller asks for; checks
// that need more than one value (ids that refer to other entries, sizes
// that must agree) stay with the caller, which names the field with
// JsonReader::fail() or an InputError of its own.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace pbd::api {

/// A JSON value with its path in the document, for reading with errors that
/// name the path. Every accessor checks what it reads and throws
/// api::InputError(field(), the value as text, what was expected); none
/// throws nlohmann's exceptions. A reader refers to the value, it does not
/// copy it: the document must outlive the reader and every reader got from
/// it (so a temporary document is refused at compile time).
class JsonReader {
 public:
  /// reason() of the error on a missing member, for a caller that words
  /// it its own way (a bundle's "<field> is missing").
  static constexpr std::string_view kMissing = "required field is missing";

  /// Reads `value`, the value at `path` of its document ("" for the
  /// document itself; a prefix such as "scene" when the document is a part
  /// of a request).
  explicit JsonReader(const nlohmann::json& value, std::string path = "");
  /// A reader of a temporary would dangle.
  explicit JsonReader(nlohmann::json&& value, std::string path = "") = delete;

  /// Path of this value: dotted keys and [i] indices, "" for the document.
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  /// The name errors give this value: path(), or "(document)" for "".
  [[nodiscard]] std::string field() const;
  /// The value itself, for what the accessors do not cover (keeping a
  /// member as it is, writing it back).
  [[nodiscard]] const nlohmann::json& raw() const noexcept { return *j_; }
  /// True when the value is JSON null.
  [[nodiscard]] bool is_null() const noexcept;

  // ------------------------------------------------------------- objects

  /// Checks that the value is an object (with any keys); returns *this.
  const JsonReader& object() const;
  /// Checks that the value is an object whose keys are all in `allowed`
  /// (an unknown key is an error on that key, listing the allowed ones);
  /// returns *this. Which keys are required, at() says.
  const JsonReader& object(std::initializer_list<std::string_view> allowed) const;
  /// The member `key` (which may be null); an error on path.key when it is
  /// missing, and on this value when it is not an object.
  [[nodiscard]] JsonReader at(std::string_view key) const;
  /// True when the object has a member `key` that is not null (an error
  /// when the value is not an object: its members cannot be read).
  [[nodiscard]] bool has(std::string_view key) const;
  /// The member `key` when has(key), else nothing.
  [[nodiscard]] std::optional<JsonReader> find(std::string_view key) const;
  /// Every member of the object, in the document's key order, for objects
  /// used as maps (keys that are names of their own).
  [[nodiscard]] std::vector<std::pair<std::string, JsonReader>> members() const;

  // -------------------------------------------------------------- arrays

  /// The elements of an array, each with its path (path[i]).
  [[nodiscard]] std::vector<JsonReader> array() const;
  /// The elements of an array of exactly `size` elements.
  [[nodiscard]] std::vector<JsonReader> array(std::size_t size) const;
  /// The elements of an array of `min_size` to `max_size` elements.
  [[nodiscard]] std::vector<JsonReader> array(std::size_t min_size, std::size_t max_size) const;
  /// The elements of an array of at least one element.
  [[nodiscard]] std::vector<JsonReader> non_empty_array() const;
  /// An array of finite numbers (an error names the element).
  [[nodiscard]] std::vector<double> numbers() const;
  /// An array of exactly `size` finite numbers.
  [[nodiscard]] std::vector<double> numbers(std::size_t size) const;
  /// An array of 3 finite numbers, e.g. a position (m) or a direction.
  [[nodiscard]] Eigen::Vector3d vec3() const;

  // ------------------------------------------------------------- scalars

  /// A finite number (an integer is a number too).
  [[nodiscard]] double number() const;
  /// A finite number in [lo, hi], in the caller's units.
  [[nodiscard]] double number(double lo, double hi) const;
  /// A finite number > 0; `expected` completes "expected ..." in the
  /// error, naming the quantity and its unit ("a positive focal length, px").
  [[nodiscard]] double positive(std::string_view expected = "a number > 0") const;
  /// A JSON integer (not 2.0) that fits an int.
  [[nodiscard]] int integer() const;
  /// A JSON integer in [lo, hi].
  [[nodiscard]] int integer(int lo, int hi) const;
  /// A JSON integer >= 0 (a count, a seed, a revision), up to 2^64 - 1.
  [[nodiscard]] std::uint64_t unsigned_integer() const;
  /// true or false.
  [[nodiscard]] bool boolean() const;
  /// A string.
  [[nodiscard]] std::string string() const;
  /// A string of at least one character.
  [[nodiscard]] std::string non_empty_string() const;
  /// A string naming an enum value: `parse` gives the value of a name or
  /// nothing; an unknown name is an error "unknown <what> (expected one
  /// of: <names>)".
  template <class E, class Parse>
  [[nodiscard]] E name(Parse parse, std::string_view what,
                       std::initializer_list<std::string_view> names) const {
    const std::string s = string();
    const std::optional<E> v = parse(s);
    if (!v) fail_unknown_name(what, names);
    return *v;
  }

  // ------------------------------------ optional members, with defaults
  // A member that is missing or null takes the default; one that is given
  // must be valid.

  /// Member `key` as number(), or `fallback`.
  [[nodiscard]] double number_or(std::string_view key, double fallback) const;
  /// Member `key` as integer(), or `fallback`.
  [[nodiscard]] int integer_or(std::string_view key, int fallback) const;
  /// Member `key` as boolean(), or `fallback`.
  [[nodiscard]] bool boolean_or(std::string_view key, bool fallback) const;
  /// Member `key` as string(), or `fallback`.
  [[nodiscard]] std::string string_or(std::string_view key, std::string fallback) const;
  /// Member `key` as string(), or nothing.
  [[nodiscard]] std::optional<std::string> optional_string(std::string_view key) const;
  /// Member `key` read by `read(const JsonReader&)`, or `fallback`.
  template <class T, class Read>
  [[nodiscard]] T get_or(std::string_view key, T fallback, Read&& read) const {
    if (const auto v = find(key)) return read(*v);
    return fallback;
  }

  /// Throws InputError on this value: field(), the value as text (cut at
  /// 80 characters), `reason`. For the checks a caller makes itself.
  [[noreturn]] void fail(const std::string& reason) const;

 private:
  [[noreturn]] void fail_type(std::string_view expected) const;
  [[noreturn]] void fail_unknown_name(std::string_view what,
                                      std::initializer_list<std::string_view> names) const;

  const nlohmann::json* j_;
  std::string path_;
};

/// Parses `text` as JSON. A syntax error is an InputError on `field` whose
/// value is the start of the text and whose reason is "not JSON: " and the
/// parser's message (with its position).
[[nodiscard]] nlohmann::json parse_json(std::string_view text,
                                        const std::string& field = "(document)");

}  // namespace pbd::api
