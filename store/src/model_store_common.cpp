#include "model_store_common.hpp"

#include <set>

#include "pbd/api/error.hpp"
#include "pbd/api/json_reader.hpp"
#include "pbd/api/model_json.hpp"

namespace pbd::store::detail {

using nlohmann::json;

std::int64_t to_us(std::chrono::system_clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::microseconds>(t.time_since_epoch()).count();
}
std::chrono::system_clock::time_point from_us(std::int64_t us) {
  return std::chrono::system_clock::time_point(
      std::chrono::duration_cast<std::chrono::system_clock::duration>(
          std::chrono::microseconds(us)));
}

IndexRows index_rows(const api::TaskModel& m) {
  IndexRows rows;
  for (std::size_t i = 0; i < m.actions.size(); ++i) {
    const auto& a = m.actions[i];
    ActionRow r;
    r.index = static_cast<int>(i);
    r.symbol = std::string(api::to_string(a.action_symbol.value));
    r.hand = std::string(api::to_string(a.hand.value));
    if (a.object_model.value) {
      if (const auto* o = m.find_object(*a.object_model.value)) r.object_label = o->label;
    }
    rows.actions.push_back(std::move(r));
  }
  std::set<std::string> seen;
  const auto add = [&](const std::string& d) {
    if (seen.insert(d).second) rows.demonstrations.push_back(d);
  };
  add(m.provenance.demonstration_id);
  for (const auto& p : m.merged_from) add(p.demonstration_id);
  return rows;
}

std::string body_text(const api::TaskModel& m, int version) {
  json j = api::to_json(m);
  j["version"] = version;
  return j.dump();
}

api::TaskModel parse_body(const std::string& body, const std::string& where, const std::string& id,
                          int version) {
  try {
    return api::task_model_from_json_text(body);
  } catch (const api::InputError& e) {
    throw StoreFailure(where + ": stored body of model " + id + " version " +
                       std::to_string(version) + " is invalid: " + e.what());
  }
}

std::vector<std::string> schema_statements(int version, const std::string& big_int) {
  if (version == 1) {
    const std::string models =
        "CREATE TABLE models (id TEXT NOT NULL, version INTEGER NOT NULL, name TEXT NOT NULL, "
        "demonstration_id TEXT NOT NULL, created_at_us " +
        big_int +
        " NOT NULL, n_actions INTEGER NOT NULL, "
        "body TEXT NOT NULL, PRIMARY KEY (id, version))";
    return {"CREATE TABLE model_heads (id TEXT PRIMARY KEY, last_version INTEGER NOT NULL)", models,
            "CREATE INDEX models_created ON models (created_at_us)"};
  }
  if (version == 2) {
    // The filter tables of list(); filled from the stored bodies by the migration.
    const std::string actions =
        "CREATE TABLE model_actions (id TEXT NOT NULL, version INTEGER NOT NULL, idx INTEGER NOT "
        "NULL, "
        "action_symbol TEXT NOT NULL, hand TEXT NOT NULL, object_label TEXT, PRIMARY KEY (id, "
        "version, idx), "
        "FOREIGN KEY (id, version) REFERENCES models (id, version) ON DELETE CASCADE)";
    const std::string demonstrations =
        "CREATE TABLE model_demonstrations (id TEXT NOT NULL, version INTEGER NOT NULL, "
        "demonstration_id TEXT NOT NULL, PRIMARY KEY (id, version, demonstration_id), "
        "FOREIGN KEY (id, version) REFERENCES models (id, version) ON DELETE CASCADE)";
    return {actions, "CREATE INDEX model_actions_symbol ON model_actions (action_symbol)",
            "CREATE INDEX model_actions_label ON model_actions (object_label)", demonstrations,
            "CREATE INDEX model_demonstrations_demo ON model_demonstrations (demonstration_id)"};
  }
  if (version == 3) {
    // list() orders by (created_at_us, id, version): with this index a
    // filtered list walks rows in order and stops at its limit instead of
    // sorting every match.
    return {
        "DROP INDEX models_created",
        "CREATE INDEX models_order ON models (created_at_us, id, version)",
    };
  }
  return {};
}

ListQuery list_query(const ModelFilter& f, std::string (*placeholder)(int n, bool is_int)) {
  ListQuery q;
  const auto param = [&](Param p) {
    const bool is_int = std::holds_alternative<std::int64_t>(p);
    q.params.push_back(std::move(p));
    return placeholder(static_cast<int>(q.params.size()), is_int);
  };
  std::string where = " WHERE 1=1";
  if (!f.all_versions)
    where += " AND m.version = (SELECT MAX(x.version) FROM models x WHERE x.id = m.id)";
  if (f.id) where += " AND m.id = " + param(*f.id);
  if (f.created_after) where += " AND m.created_at_us > " + param(to_us(*f.created_after));
  if (f.action_symbol || f.object_label || f.hand) {
    where +=
        " AND EXISTS (SELECT 1 FROM model_actions a WHERE a.id = m.id AND a.version = m.version";
    if (f.action_symbol)
      where += " AND a.action_symbol = " + param(std::string(api::to_string(*f.action_symbol)));
    if (f.object_label) where += " AND a.object_label = " + param(*f.object_label);
    if (f.hand) {
      if (*f.hand == api::ActionHand::kBoth) {
        where += " AND a.hand = 'both'";
      } else {
        where += " AND (a.hand = " + param(std::string(api::to_string(*f.hand))) +
                 " OR a.hand = 'both')";
      }
    }
    where += ")";
  }
  if (f.demonstration) {
    where +=
        " AND EXISTS (SELECT 1 FROM model_demonstrations d WHERE d.id = m.id AND d.version = "
        "m.version"
        " AND d.demonstration_id = " +
        param(*f.demonstration) + ")";
  }
  q.sql =
      "SELECT m.id, m.version, m.name, m.demonstration_id, m.created_at_us, m.n_actions FROM "
      "models m" +
      where + " ORDER BY m.created_at_us, m.id, m.version LIMIT " +
      param(static_cast<std::int64_t>(f.limit)) + " OFFSET " +
      param(static_cast<std::int64_t>(f.offset));
  return q;
}

std::vector<ImportEntry> read_import(const json& doc) {
  const api::JsonReader in(doc);
  const api::JsonReader format = in.object().at("format");
  if (format.string() != "pbd.model_store") format.fail("expected \"pbd.model_store\"");
  const api::JsonReader version = in.at("format_version");
  if (version.integer() != 1) version.fail("expected 1");
  std::vector<ImportEntry> out;
  for (const auto& e : in.at("models").array()) {
    e.object();
    ImportEntry entry;
    const api::JsonReader model = e.at("model");
    try {
      entry.model = api::task_model_from_json(model.raw());
    } catch (const api::InputError& err) {
      throw err.prefixed(model.path());
    }
    if (entry.model.version < 1) {
      throw api::InputError(model.path() + ".version", std::to_string(entry.model.version),
                            "expected a stored version >= 1");
    }
    const api::JsonReader created_at = e.at("created_at");
    entry.created_at = api::parse_utc(created_at.string(), created_at.path());
    entry.body = body_text(entry.model, entry.model.version);
    out.push_back(std::move(entry));
  }
  return out;
}

void ExportBuilder::add(std::int64_t created_at_us, const std::string& body) {
  models_.push_back(
      {{"created_at", api::format_utc(from_us(created_at_us))}, {"model", json::parse(body)}});
}

json ExportBuilder::finish() {
  return json{{"format", "pbd.model_store"}, {"format_version", 1}, {"models", std::move(models_)}};
}

}  // namespace pbd::store::detail

namespace pbd::store {

std::unique_ptr<ModelStore> open_store(const std::string& url, const StoreOptions& options,
                                       const std::string& field) {
  constexpr std::string_view kSqlite = "sqlite:", kPostgres = "postgresql:";
  const std::string_view u(url);
  if (u.starts_with(kSqlite)) {
    const std::string file(u.substr(kSqlite.size()));
    if (file.empty())
      throw api::InputError(field, url, "sqlite: needs a file name, e.g. sqlite:pbd-models.db");
    return open_sqlite_store(file, options);
  }
  if (u.starts_with(kPostgres)) {
    const std::string conn(u.substr(kPostgres.size()));
    if (conn.empty()) {
      throw api::InputError(
          field, url,
          "postgresql: needs a libpq connection string, e.g. postgresql:host=127.0.0.1 dbname=pbd");
    }
    return open_postgres_store(conn, options);
  }
  throw api::InputError(field, url,
                        "expected sqlite:<file> or postgresql:<libpq connection string>");
}

}  // namespace pbd::store
