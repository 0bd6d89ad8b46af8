#pragma once

// Checks JSON documents against the schemas of api/openapi.yaml. Supports the
// subset of OpenAPI 3.0 schema keywords the spec uses: $ref, type, nullable,
// enum, required, properties, additionalProperties: false, items, minimum.
// Anything else in a schema is reported as unsupported, so the checker can
// never silently accept what it does not understand.

#include <filesystem>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

namespace pbd::test {

class OpenApi {
 public:
  explicit OpenApi(const std::filesystem::path& spec);

  /// Schema of the JSON response `status` of `method` `path`, as a node.
  /// Throws if the spec declares no such response.
  [[nodiscard]] YAML::Node response_schema(const std::string& path, const std::string& method,
                                           int status) const;
  /// Schema components/schemas/<name>.
  [[nodiscard]] YAML::Node schema(const std::string& name) const;
  /// Every way `doc` breaks `schema`; empty when it conforms.
  [[nodiscard]] std::vector<std::string> validate(const YAML::Node& schema,
                                                  const nlohmann::json& doc) const;

 private:
  void check(const YAML::Node& schema, const nlohmann::json& doc, const std::string& where,
             std::vector<std::string>& errors) const;
  YAML::Node resolve(const YAML::Node& schema) const;
  YAML::Node root_;
};

}  // namespace pbd::test
