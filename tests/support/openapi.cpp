#include "openapi.hpp"

#include <set>
#include <stdexcept>

namespace pbd::test {

OpenApi::OpenApi(const std::filesystem::path& spec) : root_(YAML::LoadFile(spec.string())) {}

YAML::Node OpenApi::resolve(const YAML::Node& schema) const {
  YAML::Node s = schema;
  while (s["$ref"]) {
    const std::string ref = s["$ref"].as<std::string>();
    const std::string prefix = "#/components/schemas/";
    if (ref.rfind(prefix, 0) != 0) throw std::runtime_error("unsupported $ref " + ref);
    s = root_["components"]["schemas"][ref.substr(prefix.size())];
    if (!s) throw std::runtime_error("dangling $ref " + ref);
  }
  return s;
}

YAML::Node OpenApi::schema(const std::string& name) const {
  YAML::Node s = root_["components"]["schemas"][name];
  if (!s) throw std::runtime_error("no schema " + name);
  return s;
}

YAML::Node OpenApi::response_schema(const std::string& path, const std::string& method,
                                    int status) const {
  YAML::Node op = root_["paths"][path][method];
  if (!op) throw std::runtime_error("spec has no " + method + " " + path);
  YAML::Node resp = op["responses"][std::to_string(status)];
  if (!resp)
    throw std::runtime_error("spec declares no " + std::to_string(status) + " for " + method + " " +
                             path);
  YAML::Node s = resp["content"]["application/json"]["schema"];
  if (!s) throw std::runtime_error("response has no JSON schema");
  return s;
}

std::vector<std::string> OpenApi::validate(const YAML::Node& schema,
                                           const nlohmann::json& doc) const {
  std::vector<std::string> errors;
  check(schema, doc, "$", errors);
  return errors;
}

void OpenApi::check(const YAML::Node& schema_in, const nlohmann::json& doc,
                    const std::string& where, std::vector<std::string>& errors) const {
  const YAML::Node s = resolve(schema_in);
  static const std::set<std::string> kKnown = {"type",     "nullable",   "enum",
                                               "required", "properties", "additionalProperties",
                                               "items",    "minimum",    "description"};
  for (const auto& kv : s) {
    const auto key = kv.first.as<std::string>();
    if (kKnown.count(key) == 0) errors.push_back(where + ": unsupported schema keyword " + key);
  }
  if (doc.is_null()) {
    if (!(s["nullable"] && s["nullable"].as<bool>()))
      errors.push_back(where + ": null not allowed");
    return;
  }
  const std::string type = s["type"] ? s["type"].as<std::string>() : "";
  const bool type_ok =
      type.empty() || (type == "object" && doc.is_object()) ||
      (type == "array" && doc.is_array()) || (type == "string" && doc.is_string()) ||
      (type == "boolean" && doc.is_boolean()) || (type == "integer" && doc.is_number_integer()) ||
      (type == "number" && doc.is_number());
  if (!type_ok) {
    errors.push_back(where + ": expected " + type + ", got " + doc.dump());
    return;
  }
  if (s["enum"]) {
    bool found = false;
    for (const auto& e : s["enum"])
      found = found || (doc.is_string() && doc.get<std::string>() == e.as<std::string>());
    if (!found) errors.push_back(where + ": " + doc.dump() + " not in enum");
  }
  if (s["minimum"] && doc.is_number() && doc.get<double>() < s["minimum"].as<double>()) {
    errors.push_back(where + ": " + doc.dump() + " below minimum");
  }
  if (type == "object") {
    if (s["required"]) {
      for (const auto& r : s["required"]) {
        if (!doc.contains(r.as<std::string>()))
          errors.push_back(where + ": missing " + r.as<std::string>());
      }
    }
    const YAML::Node props = s["properties"];
    for (const auto& [k, v] : doc.items()) {
      if (props && props[k]) {
        check(props[k], v, where + "." + k, errors);
      } else if (s["additionalProperties"] && !s["additionalProperties"].as<bool>()) {
        errors.push_back(where + ": property " + k + " not in schema");
      }
    }
  }
  if (type == "array" && s["items"]) {
    for (std::size_t i = 0; i < doc.size(); ++i) {
      check(s["items"], doc[i], where + "[" + std::to_string(i) + "]", errors);
    }
  }
}

}  // namespace pbd::test
