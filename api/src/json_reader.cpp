#include "pbd/api/json_reader.hpp"

#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "pbd/api/error.hpp"
#include "pbd/api/format.hpp"

namespace pbd::api {

using nlohmann::json;

namespace {

std::string join(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::string index(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

// The value as the error shows it: a string as it is, anything else as
// JSON; cut so that a whole document never lands in one message.
std::string shown(const json& j) {
  std::string s = j.is_string() ? j.get<std::string>() : j.dump();
  if (s.size() > 80) s = s.substr(0, 77) + "...";
  return s;
}

std::string type_name(const json& j) {
  if (j.is_null()) return "null";
  if (j.is_boolean()) return "a boolean";
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_array()) return "an array";
  return "an object";
}

template <class List>
std::string comma_list(const List& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + std::string(n);
  return s;
}

std::string shown_number(double v) { return format_number("%g", v); }

std::string elements(std::size_t n) {
  return std::to_string(n) + (n == 1 ? " element" : " elements");
}

}  // namespace

JsonReader::JsonReader(const json& value, std::string path) : j_(&value), path_(std::move(path)) {}

std::string JsonReader::field() const { return path_.empty() ? "(document)" : path_; }

bool JsonReader::is_null() const noexcept { return j_->is_null(); }

void JsonReader::fail(const std::string& reason) const {
  throw InputError(field(), shown(*j_), reason);
}

void JsonReader::fail_type(std::string_view expected) const {
  fail("expected " + std::string(expected) + ", got " + type_name(*j_));
}

void JsonReader::fail_unknown_name(std::string_view what,
                                   std::initializer_list<std::string_view> names) const {
  fail("unknown " + std::string(what) + " (expected one of: " + comma_list(names) + ")");
}

// ---------------------------------------------------------------- objects

const JsonReader& JsonReader::object() const {
  if (!j_->is_object()) fail_type("an object");
  return *this;
}

const JsonReader& JsonReader::object(std::initializer_list<std::string_view> allowed) const {
  object();
  for (const auto& [k, v] : j_->items()) {
    bool ok = false;
    for (const std::string_view a : allowed) ok = ok || k == a;
    if (!ok)
      JsonReader(v, join(path_, k)).fail("unknown field (allowed: " + comma_list(allowed) + ")");
  }
  return *this;
}

JsonReader JsonReader::at(std::string_view key) const {
  object();
  const auto it = j_->find(key);
  if (it == j_->end()) throw InputError(join(path_, key), "", std::string(kMissing));
  return JsonReader(*it, join(path_, key));
}

bool JsonReader::has(std::string_view key) const {
  object();
  const auto it = j_->find(key);
  return it != j_->end() && !it->is_null();
}

std::optional<JsonReader> JsonReader::find(std::string_view key) const {
  if (!has(key)) return std::nullopt;
  return at(key);
}

std::vector<std::pair<std::string, JsonReader>> JsonReader::members() const {
  object();
  std::vector<std::pair<std::string, JsonReader>> out;
  out.reserve(j_->size());
  for (const auto& [k, v] : j_->items()) out.emplace_back(k, JsonReader(v, join(path_, k)));
  return out;
}

// ----------------------------------------------------------------- arrays

std::vector<JsonReader> JsonReader::array() const {
  if (!j_->is_array()) fail_type("an array");
  std::vector<JsonReader> out;
  out.reserve(j_->size());
  for (std::size_t i = 0; i < j_->size(); ++i) out.emplace_back((*j_)[i], index(path_, i));
  return out;
}

std::vector<JsonReader> JsonReader::array(std::size_t size) const {
  auto out = array();
  if (out.size() != size) {
    fail("expected " + elements(size) + ", got " + std::to_string(out.size()));
  }
  return out;
}

std::vector<JsonReader> JsonReader::array(std::size_t min_size, std::size_t max_size) const {
  auto out = array();
  if (out.size() < min_size || out.size() > max_size) {
    fail("expected " + std::to_string(min_size) + " to " + elements(max_size) + ", got " +
         std::to_string(out.size()));
  }
  return out;
}

std::vector<JsonReader> JsonReader::non_empty_array() const {
  auto out = array();
  if (out.empty()) fail("expected a non-empty array");
  return out;
}

std::vector<double> JsonReader::numbers() const {
  std::vector<double> out;
  for (const auto& v : array()) out.push_back(v.number());
  return out;
}

std::vector<double> JsonReader::numbers(std::size_t size) const {
  std::vector<double> out;
  for (const auto& v : array(size)) out.push_back(v.number());
  return out;
}

Eigen::Vector3d JsonReader::vec3() const {
  const auto v = numbers(3);
  return {v[0], v[1], v[2]};
}

// ---------------------------------------------------------------- scalars

double JsonReader::number() const {
  if (!j_->is_number()) fail_type("a number");
  const double v = j_->get<double>();
  // Parsed JSON has no NaN or infinity, but a document built in code can.
  if (!std::isfinite(v)) fail("expected a finite number");
  return v;
}

double JsonReader::number(double lo, double hi) const {
  const double v = number();
  if (v < lo || v > hi) {
    fail("expected a number in [" + shown_number(lo) + ", " + shown_number(hi) + "]");
  }
  return v;
}

double JsonReader::positive(std::string_view expected) const {
  const double v = number();
  if (!(v > 0)) fail("expected " + std::string(expected));
  return v;
}

int JsonReader::integer() const {
  if (!j_->is_number_integer()) fail_type("an integer");
  // A number above INT64_MAX is stored unsigned; get<long long>() would wrap.
  if (j_->is_number_unsigned() &&
      j_->get<std::uint64_t>() > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) {
    fail("integer out of range");
  }
  const auto v = j_->get<long long>();
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) {
    fail("integer out of range");
  }
  return static_cast<int>(v);
}

int JsonReader::integer(int lo, int hi) const {
  if (!j_->is_number_integer()) fail_type("an integer");
  // Parsed integers >= 0 are stored unsigned, the others signed; out of
  // int's range is out of [lo, hi] too, with the same message.
  bool in_range = false;
  if (j_->is_number_unsigned()) {
    const auto u = j_->get<std::uint64_t>();
    in_range = hi >= 0 && u <= static_cast<std::uint64_t>(hi) && static_cast<long long>(u) >= lo;
  } else {
    const auto s = j_->get<long long>();
    in_range = s >= lo && s <= hi;
  }
  if (!in_range) {
    fail("expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return static_cast<int>(j_->get<long long>());
}

std::uint64_t JsonReader::unsigned_integer() const {
  if (!j_->is_number_integer()) fail_type("an integer");
  if (!j_->is_number_unsigned() && j_->get<long long>() < 0) fail("expected an integer >= 0");
  return j_->get<std::uint64_t>();
}

bool JsonReader::boolean() const {
  if (!j_->is_boolean()) fail_type("true or false");
  return j_->get<bool>();
}

std::string JsonReader::string() const {
  if (!j_->is_string()) fail_type("a string");
  return j_->get<std::string>();
}

std::string JsonReader::non_empty_string() const {
  std::string s = string();
  if (s.empty()) fail("expected a non-empty string");
  return s;
}

// ------------------------------------------------------- optional members

double JsonReader::number_or(std::string_view key, double fallback) const {
  return get_or(key, fallback, [](const JsonReader& v) { return v.number(); });
}

int JsonReader::integer_or(std::string_view key, int fallback) const {
  return get_or(key, fallback, [](const JsonReader& v) { return v.integer(); });
}

bool JsonReader::boolean_or(std::string_view key, bool fallback) const {
  return get_or(key, fallback, [](const JsonReader& v) { return v.boolean(); });
}

std::string JsonReader::string_or(std::string_view key, std::string fallback) const {
  return get_or(key, std::move(fallback), [](const JsonReader& v) { return v.string(); });
}

std::optional<std::string> JsonReader::optional_string(std::string_view key) const {
  return get_or(key, std::optional<std::string>(),
                [](const JsonReader& v) { return std::optional<std::string>(v.string()); });
}

// ---------------------------------------------------------------- parsing

json parse_json(std::string_view text, const std::string& field) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError(field, std::string(text.substr(0, 40)), std::string("not JSON: ") + e.what());
  }
}

}  // namespace pbd::api
