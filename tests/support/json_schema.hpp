#pragma once

// Test support: checks JSON documents against the JSON Schema files of
// api/schemas/. Supports the subset of draft 2020-12 those files use: $ref
// to "#/$defs/<name>", type (a name or a list), enum, required, properties,
// additionalProperties: false, items, minItems, maxItems, minimum, maximum,
// exclusiveMinimum, minLength, pattern, oneOf; annotations (description,
// title, format, $schema, $id, $defs) are ignored. Any other keyword is
// reported, so the checker never silently accepts what it does not know.

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace pbd::test {

class JsonSchema {
 public:
  explicit JsonSchema(const std::filesystem::path& file);
  /// Every way `doc` breaks the schema ("$.actions[0].hand: ..."); empty when it conforms.
  [[nodiscard]] std::vector<std::string> validate(const nlohmann::json& doc) const;

 private:
  void check(const nlohmann::json& schema, const nlohmann::json& doc, const std::string& where,
             std::vector<std::string>& errors) const;
  nlohmann::json root_;
};

}  // namespace pbd::test
