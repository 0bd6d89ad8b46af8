// PostgreSQL back end of the model store (libpqxx 6). Same tables as the
// SQLite back end. Writers of one model id serialise on its model_heads row
// (SELECT ... FOR UPDATE), so concurrent puts from several machines get
// distinct versions; every write is one transaction; schema migrations run
// under a transaction-scoped advisory lock.

#include <pqxx/pqxx>

#include <mutex>

#include "model_store_common.hpp"
#include "pbd/api/model_json.hpp"

namespace pbd::learning {

namespace {

// Arbitrary key of the advisory lock that serialises schema migrations.
constexpr long long kMigrationLock = 0x70626473746f7265LL;  // "pbdstore"

std::string pg_placeholder(int n, bool is_int) {
  std::string s = std::to_string(n);
  s.insert(s.begin(), '$');  // not "$" + s: GCC 12's -Wrestrict false positive
  if (is_int) s += "::bigint";
  return s;
}

std::string param_text(const detail::Param& p) {
  if (std::holds_alternative<std::string>(p)) return std::get<std::string>(p);
  return std::to_string(std::get<std::int64_t>(p));
}

class PostgresStore final : public ModelStore {
 public:
  PostgresStore(const std::string& connection, const StoreOptions& options) : options_(options) {
    try {
      conn_ = std::make_unique<pqxx::connection>(connection);
      where_ = "postgresql:" + std::string(conn_->hostname() ? conn_->hostname() : "") + ":" +
               std::string(conn_->port() ? conn_->port() : "") + "/" + conn_->dbname();
      migrate();
    } catch (const StoreOpenError&) {
      throw;
    } catch (const std::exception& e) {
      throw StoreOpenError("postgresql (" + redact(connection) + "): cannot open the store: " + e.what());
    }
  }

  api::Result<StoredKey, StoreError> put(const api::TaskModel& model, std::optional<int> expected_latest) override {
    api::validate(model);
    std::lock_guard lock(mutex_);
    return guarded([&] {
      pqxx::work txn(*conn_);
      // The upsert locks the id's head row until commit: writers of one id take turns here.
      const auto head = txn.exec_params1(
          "INSERT INTO model_heads (id, last_version) VALUES ($1, 0) ON CONFLICT (id) DO UPDATE "
          "SET last_version = model_heads.last_version RETURNING last_version, "
          "(SELECT MAX(version) FROM models WHERE id = $1)",
          model.id);
      const int last = head[0].as<int>();
      const int latest = head[1].is_null() ? 0 : head[1].as<int>();
      if (expected_latest && *expected_latest != latest) return detail::conflict(model.id, *expected_latest, latest);
      const int version = last + 1;
      const auto now = std::chrono::floor<std::chrono::milliseconds>(std::chrono::system_clock::now());
      insert(txn, model, version, detail::body_text(model, version), detail::to_us(now));
      hook("commit");
      txn.commit();
      return api::Result<StoredKey, StoreError>::ok({model.id, version, now});
    });
  }

  api::Result<api::TaskModel, StoreError> get(const std::string& id, std::optional<int> version) override {
    std::lock_guard lock(mutex_);
    return guarded([&] {
      pqxx::nontransaction txn(*conn_);  // one statement: no BEGIN/COMMIT round trips
      const pqxx::result r =
          version ? txn.exec_params("SELECT body, version FROM models WHERE id = $1 AND version = $2", id, *version)
                  : txn.exec_params("SELECT body, version FROM models WHERE id = $1 ORDER BY version DESC LIMIT 1", id);
      if (r.empty()) return api::Result<api::TaskModel, StoreError>::fail(detail::not_found(id, version));
      return api::Result<api::TaskModel, StoreError>::ok(
          detail::parse_body(r[0][0].as<std::string>(), where_, id, r[0][1].as<int>()));
    });
  }

  std::vector<ModelSummary> list(const ModelFilter& filter) override {
    std::lock_guard lock(mutex_);
    return guarded([&] {
      const auto q = detail::list_query(filter, pg_placeholder);
      std::vector<std::string> params;
      params.reserve(q.params.size());
      for (const auto& p : q.params) params.push_back(param_text(p));
      pqxx::nontransaction txn(*conn_);
      const pqxx::result r = txn.exec_params(q.sql, pqxx::prepare::make_dynamic_params(params));
      std::vector<ModelSummary> out;
      out.reserve(r.size());
      for (const auto& row : r) {
        out.push_back({row[0].as<std::string>(), row[1].as<int>(), row[2].as<std::string>(), row[3].as<std::string>(),
                       detail::from_us(row[4].as<std::int64_t>()), row[5].as<int>()});
      }
      return out;
    });
  }

  int remove(const std::string& id, std::optional<int> version) override {
    std::lock_guard lock(mutex_);
    return guarded([&] {
      pqxx::work txn(*conn_);
      // Under the head lock, so that a delete and a put of one id do not interleave.
      txn.exec_params("SELECT last_version FROM model_heads WHERE id = $1 FOR UPDATE", id);
      const pqxx::result r = version ? txn.exec_params("DELETE FROM models WHERE id = $1 AND version = $2", id, *version)
                                     : txn.exec_params("DELETE FROM models WHERE id = $1", id);
      txn.commit();
      return static_cast<int>(r.affected_rows());  // index rows go by ON DELETE CASCADE
    });
  }

  nlohmann::json export_json() override {
    std::lock_guard lock(mutex_);
    return guarded([&] {
      // One snapshot for the whole export.
      pqxx::transaction<pqxx::isolation_level::repeatable_read, pqxx::readwrite_policy::read_only> txn(*conn_);
      detail::ExportBuilder b;
      for (const auto& row : txn.exec("SELECT created_at_us, body FROM models ORDER BY id, version")) {
        b.add(row[0].as<std::int64_t>(), row[1].as<std::string>());
      }
      return b.finish();
    });
  }

  api::Result<int, StoreError> import_json(const nlohmann::json& doc) override {
    const auto entries = detail::read_import(doc);
    std::lock_guard lock(mutex_);
    return guarded([&] {
      pqxx::work txn(*conn_);
      int added = 0;
      for (std::size_t i = 0; i < entries.size(); ++i) {
        const auto& e = entries[i];
        txn.exec_params0("INSERT INTO model_heads (id, last_version) VALUES ($1, 0) ON CONFLICT (id) DO NOTHING",
                         e.model.id);
        txn.exec_params1("SELECT last_version FROM model_heads WHERE id = $1 FOR UPDATE", e.model.id);
        const auto r = txn.exec_params("SELECT body FROM models WHERE id = $1 AND version = $2", e.model.id,
                                       e.model.version);
        if (!r.empty()) {
          if (r[0][0].as<std::string>() == e.body) continue;
          return api::Result<int, StoreError>::fail(
              {StoreErrorKind::kVersionConflict, "models[" + std::to_string(i) + "].model.version",
               "model " + e.model.id + " version " + std::to_string(e.model.version) +
                   " is already stored with a different body"});
        }
        insert(txn, e.model, e.model.version, e.body, detail::to_us(e.created_at));
        ++added;
      }
      hook("commit");
      txn.commit();
      if (added > 1000) {
        // A bulk change: fresh planner statistics now rather than at autovacuum's next round.
        pqxx::nontransaction(*conn_).exec0("ANALYZE models, model_actions, model_demonstrations");
      }
      return api::Result<int, StoreError>::ok(added);
    });
  }

  int schema_version() override {
    std::lock_guard lock(mutex_);
    return guarded([&] {
      pqxx::read_transaction txn(*conn_);
      return txn.exec1("SELECT version FROM pbd_schema")[0].as<int>();
    });
  }

  [[nodiscard]] std::string describe() const override { return where_; }

 private:
  // Turns libpqxx exceptions into StoreFailure naming the database.
  template <class F>
  auto guarded(F&& f) -> decltype(f()) {
    try {
      return f();
    } catch (const pqxx::failure& e) {
      throw StoreFailure(where_ + ": " + e.what());
    }
  }

  static std::string redact(const std::string& connection) {
    const auto p = connection.find("password");
    return p == std::string::npos ? connection : connection.substr(0, p) + "password=...";
  }

  void hook(std::string_view stage) const {
    if (options_.fault_hook) options_.fault_hook(stage);
  }

  void insert(pqxx::work& txn, const api::TaskModel& m, int version, const std::string& body, std::int64_t created_us) {
    txn.exec_params0(
        "INSERT INTO models (id, version, name, demonstration_id, created_at_us, n_actions, body) "
        "VALUES ($1, $2, $3, $4, $5, $6, $7)",
        m.id, version, m.name, m.provenance.demonstration_id, created_us, static_cast<int>(m.actions.size()), body);
    hook("model");
    if (schema_ >= 2) insert_index(txn, m, version);
    hook("index");
    txn.exec_params0("UPDATE model_heads SET last_version = GREATEST(last_version, $2) WHERE id = $1", m.id, version);
  }

  // One multi-row INSERT per table (one round trip each, however many actions).
  static void insert_index(pqxx::work& txn, const api::TaskModel& m, int version) {
    const auto rows = detail::index_rows(m);
    if (!rows.actions.empty()) {
      std::string sql = "INSERT INTO model_actions (id, version, idx, action_symbol, hand, object_label) VALUES ";
      std::vector<const char*> params;  // nullptr is SQL NULL
      const std::string version_text = std::to_string(version);
      std::vector<std::string> indices;
      indices.reserve(rows.actions.size());
      for (const auto& a : rows.actions) indices.push_back(std::to_string(a.index));
      for (std::size_t i = 0; i < rows.actions.size(); ++i) {
        const auto& a = rows.actions[i];
        const std::size_t b = params.size();
        sql += (i == 0 ? "(" : ", (") + pg_placeholder(static_cast<int>(b + 1), false) + ", " +
               pg_placeholder(static_cast<int>(b + 2), false) + "::integer, " +
               pg_placeholder(static_cast<int>(b + 3), false) + "::integer, " +
               pg_placeholder(static_cast<int>(b + 4), false) + ", " + pg_placeholder(static_cast<int>(b + 5), false) +
               ", " + pg_placeholder(static_cast<int>(b + 6), false) + ")";
        params.insert(params.end(), {m.id.c_str(), version_text.c_str(), indices[i].c_str(), a.symbol.c_str(),
                                     a.hand.c_str(), a.object_label ? a.object_label->c_str() : nullptr});
      }
      txn.exec_params0(sql, pqxx::prepare::make_dynamic_params(params));
    }
    std::string sql = "INSERT INTO model_demonstrations (id, version, demonstration_id) VALUES ";
    std::vector<const char*> params;
    const std::string version_text = std::to_string(version);
    for (std::size_t i = 0; i < rows.demonstrations.size(); ++i) {
      const std::size_t b = params.size();
      sql += (i == 0 ? "(" : ", (") + pg_placeholder(static_cast<int>(b + 1), false) + ", " +
             pg_placeholder(static_cast<int>(b + 2), false) + "::integer, " +
             pg_placeholder(static_cast<int>(b + 3), false) + ")";
      params.insert(params.end(), {m.id.c_str(), version_text.c_str(), rows.demonstrations[i].c_str()});
    }
    txn.exec_params0(sql, pqxx::prepare::make_dynamic_params(params));
  }

  void migrate() {
    const int target = options_.schema_version > 0 ? options_.schema_version : kStoreSchemaVersion;
    pqxx::work txn(*conn_);
    // Session setting (not SET LOCAL): how long any later statement waits for a lock.
    txn.exec0("SET lock_timeout = " + std::to_string(options_.busy_timeout_ms));
    txn.exec_params("SELECT pg_advisory_xact_lock($1)", kMigrationLock);
    txn.exec0("CREATE TABLE IF NOT EXISTS pbd_schema (version INTEGER NOT NULL)");
    const auto r = txn.exec("SELECT version FROM pbd_schema");
    if (r.empty()) txn.exec0("INSERT INTO pbd_schema (version) VALUES (0)");
    schema_ = r.empty() ? 0 : r[0][0].as<int>();
    if (schema_ > kStoreSchemaVersion) {
      throw StoreOpenError(where_ + ": schema version " + std::to_string(schema_) +
                           " was written by a newer pbd (this one knows up to " +
                           std::to_string(kStoreSchemaVersion) + ")");
    }
    for (int v = schema_ + 1; v <= target; ++v) {
      for (const auto& sql : detail::schema_statements(v, "BIGINT")) txn.exec0(sql);
      if (v == 2) {
        for (const auto& row : txn.exec("SELECT id, version, body FROM models")) {
          const auto id = row[0].as<std::string>();
          const int version = row[1].as<int>();
          insert_index(txn, detail::parse_body(row[2].as<std::string>(), where_, id, version), version);
        }
      }
      txn.exec_params0("UPDATE pbd_schema SET version = $1", v);
      schema_ = v;
    }
    txn.commit();
  }

  StoreOptions options_;
  std::unique_ptr<pqxx::connection> conn_;
  std::string where_;
  std::mutex mutex_;
  int schema_ = 0;
};

}  // namespace

std::unique_ptr<ModelStore> open_postgres_store(const std::string& connection, const StoreOptions& options) {
  return std::make_unique<PostgresStore>(connection, options);
}

}  // namespace pbd::learning
