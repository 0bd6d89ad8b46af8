#pragma once

// What the two model-store back ends share: the tables, the rows that index a
// model for list(), the SQL of list(), the export/import document. Private
// to store/src.

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "pbd/store/model_store.hpp"

namespace pbd::store::detail {

/// Microseconds since the Unix epoch.
std::int64_t to_us(std::chrono::system_clock::time_point t);
std::chrono::system_clock::time_point from_us(std::int64_t us);

/// One row of model_actions.
struct ActionRow {
  int index = 0;
  std::string symbol;
  std::string hand;
  std::optional<std::string> object_label;
};

/// The index rows of a model.
struct IndexRows {
  std::vector<ActionRow> actions;
  std::vector<std::string> demonstrations;  ///< own and merged-from ids, unique
};
IndexRows index_rows(const api::TaskModel& m);

/// The stored body: the model's JSON with `version` set.
std::string body_text(const api::TaskModel& m, int version);
/// Parses a stored body; throws StoreFailure naming `where`, id and version.
api::TaskModel parse_body(const std::string& body, const std::string& where, const std::string& id,
                          int version);

/// DDL of one schema version (1-based), for both back ends. `big_int` is the
/// 64-bit integer type name.
std::vector<std::string> schema_statements(int version, const std::string& big_int);

/// A statement parameter.
using Param = std::variant<std::string, std::int64_t>;

/// SQL of list(): `placeholder(n, is_int)` writes the n-th (1-based) placeholder.
struct ListQuery {
  std::string sql;  ///< selects id, version, name, demonstration_id, created_at_us, n_actions
  std::vector<Param> params;
};
ListQuery list_query(const ModelFilter& f, std::string (*placeholder)(int n, bool is_int));

/// One model of an import document.
struct ImportEntry {
  api::TaskModel model;
  std::string body;  ///< body_text(model, model.version)
  std::chrono::system_clock::time_point created_at{};
};
/// Reads an export_json() document; throws api::InputError naming the JSON
/// path (models[i].model... for the models).
std::vector<ImportEntry> read_import(const nlohmann::json& doc);

/// An export_json() document from (created_at_us, body) rows.
class ExportBuilder {
 public:
  void add(std::int64_t created_at_us, const std::string& body);
  nlohmann::json finish();

 private:
  nlohmann::json models_ = nlohmann::json::array();
};

inline api::Result<StoredKey, StoreError> conflict(const std::string& id, int expected,
                                                   int actual) {
  return api::Result<StoredKey, StoreError>::fail(
      {StoreErrorKind::kVersionConflict, "version",
       "model " + id + ": expected latest version " + std::to_string(expected) +
           ", the store has " + std::to_string(actual)});
}

inline StoreError not_found(const std::string& id, std::optional<int> version) {
  return {
      StoreErrorKind::kNotFound, version ? "version" : "id",
      version ? "model " + id + " has no version " + std::to_string(*version) : "no model " + id};
}

}  // namespace pbd::store::detail
