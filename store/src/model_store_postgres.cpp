// PostgreSQL back end of the model store (libpqxx 6). Same tables as the
// SQLite back end. Writers of one model id serialise on its model_heads row
// (SELECT ... FOR UPDATE), so concurrent puts from several machines get
// distinct versions; every write is one transaction; schema migrations run
// under a transaction-scoped advisory lock.
//
// Change token: a trigger on `models` (installed by migrate()) sends
// NOTIFY pbd_store at the commit of any statement that changes it, from any
// client; a second connection of this store object only LISTENs, on a
// thread that moves the token as notifications arrive, and change_token()
// reads it (no round trip, no lock, no system call). So a commit by another
// connection is reflected once its notification has arrived, which
// PostgreSQL sends when the commit is done: a short window (under a
// millisecond on one host), not none as with SQLite. This object's own
// commits are reflected at once.

#include <libpq-fe.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <pqxx/pqxx>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <thread>

#include "model_store_common.hpp"
#include "pbd/api/model_json.hpp"

namespace pbd::store {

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

// The channel of the commit notifications, and the trigger that sends them.
constexpr const char* kChannel = "pbd_store";
constexpr const char* kNotifyFunction =
    "CREATE OR REPLACE FUNCTION pbd_store_changed() RETURNS trigger LANGUAGE plpgsql AS "
    "$$ BEGIN PERFORM pg_notify('pbd_store', ''); RETURN NULL; END $$";
constexpr const char* kNotifyTrigger =
    "CREATE TRIGGER pbd_store_changed AFTER INSERT OR UPDATE OR DELETE OR TRUNCATE ON models "
    "FOR EACH STATEMENT EXECUTE FUNCTION pbd_store_changed()";

// A libpq connection that only LISTENs on kChannel, served by a thread of
// its own that sleeps in poll() until a notification (or a loss) arrives,
// so that change_token() reads two atomics: no lock, no system call. libpq,
// not libpqxx: libpqxx 6 reopens a broken connection behind its receivers'
// back, and a listener must know when it missed notifications. TCP
// keepalives and a connect timeout unless the connection string sets its
// own, so that a server gone without a word is noticed in about 11 s rather
// than the system's two hours. A lost connection is opened again at once, then once a second.
class CommitListener {
 public:
  /// Connects once before returning (a failure is retried by the thread);
  /// moves `changes` for each batch of notifications and each new
  /// connection (one may have missed notifications).
  CommitListener(std::string connection, std::atomic<std::uint64_t>& changes)
      : connection_(std::move(connection)), changes_(changes), stop_fd_(eventfd(0, EFD_CLOEXEC)) {
    if (stop_fd_ < 0) throw std::runtime_error(std::string("eventfd: ") + std::strerror(errno));
    (void)connect();
    thread_ = std::thread([this] { run(); });
  }
  ~CommitListener() {
    const std::uint64_t one = 1;
    (void)!write(stop_fd_, &one, sizeof one);
    thread_.join();
    if (conn_ != nullptr) PQfinish(conn_);
    close(stop_fd_);
  }
  CommitListener(const CommitListener&) = delete;
  CommitListener& operator=(const CommitListener&) = delete;

  /// True while the connection is up: every notification that reached it
  /// has moved `changes` (up to the thread's wake-up).
  [[nodiscard]] bool listening() const noexcept {
    return listening_.load(std::memory_order_acquire);
  }

 private:
  bool connect() {
    // A connect that cannot reach the server gives up after 10 s (the
    // destructor waits for a connect in progress).
    const char* keys[] = {"connect_timeout",
                          "keepalives",
                          "keepalives_idle",
                          "keepalives_interval",
                          "keepalives_count",
                          "dbname",
                          nullptr};
    const char* values[] = {"10", "1", "5", "2", "3", connection_.c_str(), nullptr};
    conn_ = PQconnectdbParams(keys, values,
                              1);  // the string, expanded last, overrides the defaults before it
    bool ok = conn_ != nullptr && PQstatus(conn_) == CONNECTION_OK;
    if (ok) {
      // The server's notices here ("terminating connection due to
      // administrator command") would go to stderr; a loss is handled.
      PQsetNoticeProcessor(
          conn_, [](void*, const char*) {}, nullptr);
      PGresult* r = PQexec(conn_, (std::string("LISTEN ") + kChannel).c_str());
      ok = PQresultStatus(r) == PGRES_COMMAND_OK && PQsetnonblocking(conn_, 1) == 0;
      PQclear(r);
    }
    if (!ok) {
      PQfinish(conn_);
      conn_ = nullptr;
      return false;
    }
    changes_.fetch_add(
        1, std::memory_order_release);  // before listening_: no reader pairs the old token with it
    listening_.store(true, std::memory_order_release);
    return true;
  }

  void run() {
    for (;;) {
      pollfd fds[2] = {{stop_fd_, POLLIN, 0}, {conn_ != nullptr ? PQsocket(conn_) : -1, POLLIN, 0}};
      // Without a connection: the stop event, or a second until the next try.
      const int n = poll(fds, conn_ != nullptr ? 2 : 1, conn_ != nullptr ? -1 : 1000);
      if (n < 0 && errno != EINTR) return;
      if (fds[0].revents != 0) return;
      if (conn_ == nullptr) {
        (void)connect();
        continue;
      }
      if (fds[1].revents == 0) continue;
      if (PQconsumeInput(conn_) == 0 || PQstatus(conn_) != CONNECTION_OK) {
        listening_.store(false, std::memory_order_release);
        PQfinish(conn_);
        conn_ = nullptr;
        (void)connect();  // at once; after a failed try, once a second
        continue;
      }
      int notes = 0;
      while (PGnotify* note = PQnotifies(conn_)) {
        PQfreemem(note);
        ++notes;
      }
      if (notes > 0) changes_.fetch_add(1, std::memory_order_release);
    }
  }

  std::string connection_;
  std::atomic<std::uint64_t>& changes_;
  int stop_fd_;
  PGconn* conn_ = nullptr;  ///< the thread's after the constructor
  std::atomic<bool> listening_{false};
  std::thread thread_;
};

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
      throw StoreOpenError("postgresql (" + redact(connection) +
                           "): cannot open the store: " + e.what());
    }
    listener_ = std::make_unique<CommitListener>(connection, changes_);
  }

  /// See the file comment. nullopt while the listening connection is lost.
  std::optional<std::uint64_t> change_token() override {
    if (!listener_->listening()) return std::nullopt;
    return changes_.load(std::memory_order_acquire);
  }

  api::Result<StoredKey, StoreError> put(const api::TaskModel& model,
                                         std::optional<int> expected_latest) override {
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
      if (expected_latest && *expected_latest != latest)
        return detail::conflict(model.id, *expected_latest, latest);
      const int version = last + 1;
      const auto now =
          std::chrono::floor<std::chrono::milliseconds>(std::chrono::system_clock::now());
      insert(txn, model, version, detail::body_text(model, version), detail::to_us(now));
      hook("commit");
      txn.commit();
      changes_.fetch_add(1);
      return api::Result<StoredKey, StoreError>::ok({model.id, version, now});
    });
  }

  api::Result<api::TaskModel, StoreError> get(const std::string& id,
                                              std::optional<int> version) override {
    std::lock_guard lock(mutex_);
    return guarded([&] {
      pqxx::nontransaction txn(*conn_);  // one statement: no BEGIN/COMMIT round trips
      const pqxx::result r =
          version
              ? txn.exec_params("SELECT body, version FROM models WHERE id = $1 AND version = $2",
                                id, *version)
              : txn.exec_params(
                    "SELECT body, version FROM models WHERE id = $1 ORDER BY version DESC LIMIT 1",
                    id);
      if (r.empty())
        return api::Result<api::TaskModel, StoreError>::fail(detail::not_found(id, version));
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
        out.push_back({row[0].as<std::string>(), row[1].as<int>(), row[2].as<std::string>(),
                       row[3].as<std::string>(), detail::from_us(row[4].as<std::int64_t>()),
                       row[5].as<int>()});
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
      const pqxx::result r =
          version
              ? txn.exec_params("DELETE FROM models WHERE id = $1 AND version = $2", id, *version)
              : txn.exec_params("DELETE FROM models WHERE id = $1", id);
      txn.commit();
      changes_.fetch_add(1);
      return static_cast<int>(r.affected_rows());  // index rows go by ON DELETE CASCADE
    });
  }

  nlohmann::json export_json() override {
    std::lock_guard lock(mutex_);
    return guarded([&] {
      // One snapshot for the whole export.
      pqxx::transaction<pqxx::isolation_level::repeatable_read, pqxx::readwrite_policy::read_only>
          txn(*conn_);
      detail::ExportBuilder b;
      for (const auto& row :
           txn.exec("SELECT created_at_us, body FROM models ORDER BY id, version")) {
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
        txn.exec_params0(
            "INSERT INTO model_heads (id, last_version) VALUES ($1, 0) ON CONFLICT (id) DO NOTHING",
            e.model.id);
        txn.exec_params1("SELECT last_version FROM model_heads WHERE id = $1 FOR UPDATE",
                         e.model.id);
        const auto r = txn.exec_params("SELECT body FROM models WHERE id = $1 AND version = $2",
                                       e.model.id, e.model.version);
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
      changes_.fetch_add(1);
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

  void insert(pqxx::work& txn, const api::TaskModel& m, int version, const std::string& body,
              std::int64_t created_us) {
    txn.exec_params0(
        "INSERT INTO models (id, version, name, demonstration_id, created_at_us, n_actions, body) "
        "VALUES ($1, $2, $3, $4, $5, $6, $7)",
        m.id, version, m.name, m.provenance.demonstration_id, created_us,
        static_cast<int>(m.actions.size()), body);
    hook("model");
    if (schema_ >= 2) insert_index(txn, m, version);
    hook("index");
    txn.exec_params0(
        "UPDATE model_heads SET last_version = GREATEST(last_version, $2) WHERE id = $1", m.id,
        version);
  }

  // One multi-row INSERT per table (one round trip each, however many actions).
  static void insert_index(pqxx::work& txn, const api::TaskModel& m, int version) {
    const auto rows = detail::index_rows(m);
    if (!rows.actions.empty()) {
      std::string sql =
          "INSERT INTO model_actions (id, version, idx, action_symbol, hand, object_label) VALUES ";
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
               pg_placeholder(static_cast<int>(b + 4), false) + ", " +
               pg_placeholder(static_cast<int>(b + 5), false) + ", " +
               pg_placeholder(static_cast<int>(b + 6), false) + ")";
        params.insert(params.end(),
                      {m.id.c_str(), version_text.c_str(), indices[i].c_str(), a.symbol.c_str(),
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
      params.insert(params.end(),
                    {m.id.c_str(), version_text.c_str(), rows.demonstrations[i].c_str()});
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
          insert_index(txn, detail::parse_body(row[2].as<std::string>(), where_, id, version),
                       version);
        }
      }
      txn.exec_params0("UPDATE pbd_schema SET version = $1", v);
      schema_ = v;
    }
    // The commit notifications of change_token(), whatever the schema
    // version (a trigger, not a schema change: a pbd without it just asks the
    // database).
    if (schema_ >= 1 && txn.exec("SELECT 1 FROM pg_trigger WHERE tgrelid = 'models'::regclass AND "
                                 "tgname = 'pbd_store_changed'")
                            .empty()) {
      txn.exec0(kNotifyFunction);
      txn.exec0(kNotifyTrigger);
    }
    txn.commit();
  }

  StoreOptions options_;
  std::unique_ptr<pqxx::connection> conn_;
  std::string where_;
  std::mutex mutex_;
  int schema_ = 0;
  std::atomic<std::uint64_t> changes_{
      0};  ///< the token: own commits, notification batches, new listeners
  std::unique_ptr<CommitListener> listener_;  ///< after changes_, which its thread moves
};

}  // namespace

std::unique_ptr<ModelStore> open_postgres_store(const std::string& connection,
                                                const StoreOptions& options) {
  return std::make_unique<PostgresStore>(connection, options);
}

}  // namespace pbd::store
