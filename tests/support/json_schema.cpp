#include "json_schema.hpp"

#include <fstream>
#include <regex>
#include <set>
#include <stdexcept>

namespace pbd::test {

using nlohmann::json;

JsonSchema::JsonSchema(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  root_ = json::parse(in);
}

std::vector<std::string> JsonSchema::validate(const json& doc) const {
  std::vector<std::string> errors;
  check(root_, doc, "$", errors);
  return errors;
}

namespace {
bool has_type(const json& doc, const std::string& type) {
  if (type == "object") return doc.is_object();
  if (type == "array") return doc.is_array();
  if (type == "string") return doc.is_string();
  if (type == "boolean") return doc.is_boolean();
  if (type == "integer") return doc.is_number_integer();
  if (type == "number") return doc.is_number();
  if (type == "null") return doc.is_null();
  throw std::runtime_error("unknown type " + type);
}
}  // namespace

void JsonSchema::check(const json& schema_in, const json& doc, const std::string& where,
                       std::vector<std::string>& errors) const {
  const json* s = &schema_in;
  if (s->contains("$ref")) {
    const std::string ref = (*s)["$ref"].get<std::string>();
    const std::string prefix = "#/$defs/";
    if (ref.rfind(prefix, 0) != 0) throw std::runtime_error("unsupported $ref " + ref);
    const auto& defs = root_.at("$defs");
    const std::string name = ref.substr(prefix.size());
    if (!defs.contains(name)) throw std::runtime_error("dangling $ref " + ref);
    check(defs.at(name), doc, where, errors);
  }
  static const std::set<std::string> kKnown = {
      "$ref",      "type",     "enum",     "required",    "properties", "additionalProperties",
      "items",     "minItems", "maxItems", "minimum",     "maximum",    "exclusiveMinimum",
      "minLength", "pattern",  "oneOf",    "description", "title",      "format",
      "$schema",   "$id",      "$defs"};
  for (const auto& [key, value] : s->items()) {
    if (kKnown.count(key) == 0) errors.push_back(where + ": unsupported schema keyword " + key);
  }
  if (s->contains("type")) {
    const json& t = (*s)["type"];
    bool ok = false;
    if (t.is_string()) {
      ok = has_type(doc, t.get<std::string>());
    } else {
      for (const auto& one : t) ok = ok || has_type(doc, one.get<std::string>());
    }
    if (!ok) {
      errors.push_back(where + ": expected type " + t.dump() + ", got " + doc.dump().substr(0, 60));
      return;
    }
  }
  if (s->contains("enum")) {
    bool found = false;
    for (const auto& e : (*s)["enum"]) found = found || e == doc;
    if (!found) errors.push_back(where + ": " + doc.dump().substr(0, 60) + " not in enum");
  }
  if (s->contains("oneOf")) {
    int matches = 0;
    for (const auto& alt : (*s)["oneOf"]) {
      std::vector<std::string> e;
      check(alt, doc, where, e);
      if (e.empty()) ++matches;
    }
    if (matches != 1)
      errors.push_back(where + ": matches " + std::to_string(matches) + " of oneOf, not 1");
  }
  if (doc.is_number()) {
    const double v = doc.get<double>();
    if (s->contains("minimum") && v < (*s)["minimum"].get<double>())
      errors.push_back(where + ": below minimum");
    if (s->contains("maximum") && v > (*s)["maximum"].get<double>())
      errors.push_back(where + ": above maximum");
    if (s->contains("exclusiveMinimum") && v <= (*s)["exclusiveMinimum"].get<double>()) {
      errors.push_back(where + ": not above exclusiveMinimum");
    }
  }
  if (doc.is_string()) {
    const auto text = doc.get<std::string>();
    if (s->contains("minLength") && text.size() < (*s)["minLength"].get<std::size_t>()) {
      errors.push_back(where + ": shorter than minLength");
    }
    if (s->contains("pattern") &&
        !std::regex_search(text, std::regex((*s)["pattern"].get<std::string>()))) {
      errors.push_back(where + ": does not match pattern");
    }
  }
  if (doc.is_object()) {
    if (s->contains("required")) {
      for (const auto& r : (*s)["required"]) {
        if (!doc.contains(r.get<std::string>()))
          errors.push_back(where + ": missing " + r.get<std::string>());
      }
    }
    const json props = s->value("properties", json::object());
    for (const auto& [k, v] : doc.items()) {
      if (props.contains(k)) {
        check(props[k], v, where + "." + k, errors);
      } else if (s->contains("additionalProperties") && !(*s)["additionalProperties"].get<bool>()) {
        errors.push_back(where + ": property " + k + " not in schema");
      }
    }
  }
  if (doc.is_array()) {
    if (s->contains("minItems") && doc.size() < (*s)["minItems"].get<std::size_t>()) {
      errors.push_back(where + ": fewer than minItems");
    }
    if (s->contains("maxItems") && doc.size() > (*s)["maxItems"].get<std::size_t>()) {
      errors.push_back(where + ": more than maxItems");
    }
    if (s->contains("items")) {
      for (std::size_t i = 0; i < doc.size(); ++i) {
        check((*s)["items"], doc[i], where + "[" + std::to_string(i) + "]", errors);
      }
    }
  }
}

}  // namespace pbd::test
