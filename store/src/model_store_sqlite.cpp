// SQLite back end of the model store: one file in WAL mode; every write is
// one BEGIN IMMEDIATE transaction (writers in other threads or processes
// wait for the lock up to busy_timeout_ms); schema migrations run in one
// transaction at open, after read-only checks, so that a corrupt or foreign
// file is refused without being written.

#include <sqlite3.h>

#include <array>
#include <chrono>
#include <cstring>
#include <mutex>
#include <thread>

#include "model_store_common.hpp"
#include "pbd/api/model_json.hpp"

namespace pbd::store {

namespace {

using detail::Param;

class Db;

// A prepared statement; reset on every use.
class Stmt {
 public:
  Stmt(Db& db, const std::string& sql);
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  Stmt(Stmt&&) = delete;
  Stmt& operator=(Stmt&&) = delete;

  Stmt& reset() {
    sqlite3_reset(s_);
    sqlite3_clear_bindings(s_);
    return *this;
  }
  Stmt& bind(int i, const std::string& v) {
    check(sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
    return *this;
  }
  Stmt& bind(int i, std::int64_t v) {
    check(sqlite3_bind_int64(s_, i, v));
    return *this;
  }
  Stmt& bind_null(int i) {
    check(sqlite3_bind_null(s_, i));
    return *this;
  }
  Stmt& bind(int i, const Param& p) {
    if (std::holds_alternative<std::string>(p)) return bind(i, std::get<std::string>(p));
    return bind(i, std::get<std::int64_t>(p));
  }
  /// Steps once; true if a row is available.
  bool step();
  void run() {
    while (step()) {
    }
  }
  [[nodiscard]] sqlite3_stmt* handle() const { return s_; }
  [[nodiscard]] std::int64_t integer(int col) const { return sqlite3_column_int64(s_, col); }
  [[nodiscard]] bool is_null(int col) const { return sqlite3_column_type(s_, col) == SQLITE_NULL; }
  [[nodiscard]] std::string text(int col) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s_, col));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(s_, col)))
             : std::string();
  }

 private:
  void check(int rc);
  Db& db_;
  sqlite3_stmt* s_ = nullptr;
};

class Db {
 public:
  Db(const std::filesystem::path& file, int busy_timeout_ms) : file_(file) {
    const int rc =
        sqlite3_open_v2(file.c_str(), &db_,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
    if (rc != SQLITE_OK) {
      const std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
      sqlite3_close(db_);
      db_ = nullptr;
      throw StoreOpenError(where() + ": cannot open: " + msg);
    }
    sqlite3_extended_result_codes(db_, 1);
    sqlite3_busy_timeout(db_, busy_timeout_ms);
  }
  ~Db() { sqlite3_close_v2(db_); }
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;
  Db(Db&&) = delete;
  Db& operator=(Db&&) = delete;

  [[nodiscard]] sqlite3* get() const { return db_; }
  [[nodiscard]] std::string where() const { return "sqlite:" + file_.string(); }
  [[noreturn]] void fail(int rc, const std::string& what) const {
    throw StoreFailure(where() + ": " + what + ": " + sqlite3_errmsg(db_) + " (" +
                       sqlite3_errstr(rc) + ")");
  }
  void exec(const std::string& sql) {
    char* err = nullptr;
    const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
    if (rc != SQLITE_OK) {
      const std::string msg = err ? err : sqlite3_errstr(rc);
      sqlite3_free(err);
      throw StoreFailure(where() + ": " + sql.substr(0, 60) + ": " + msg);
    }
  }
  /// Resets every cached statement: a statement left part way holds a read
  /// snapshot, and a later BEGIN IMMEDIATE on a stale snapshot fails at once
  /// (SQLITE_BUSY_SNAPSHOT) instead of waiting for the lock.
  void reset_all() {
    for (auto& entry : cache_) sqlite3_reset(entry.second->handle());
  }
  /// Statement from the cache (one per SQL text), reset.
  Stmt& cached(const std::string& sql) {
    for (auto& [text, stmt] : cache_) {
      if (text == sql) return stmt->reset();
    }
    cache_.emplace_back(sql, std::make_unique<Stmt>(*this, sql));
    return *cache_.back().second;
  }

 private:
  std::filesystem::path file_;
  sqlite3* db_ = nullptr;
  std::vector<std::pair<std::string, std::unique_ptr<Stmt>>> cache_;
};

Stmt::Stmt(Db& db, const std::string& sql) : db_(db) {
  const int rc =
      sqlite3_prepare_v2(db.get(), sql.c_str(), static_cast<int>(sql.size()), &s_, nullptr);
  if (rc != SQLITE_OK) db.fail(rc, "prepare " + sql.substr(0, 60));
}
void Stmt::check(int rc) {
  if (rc != SQLITE_OK) db_.fail(rc, "bind");
}
bool Stmt::step() {
  const int rc = sqlite3_step(s_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) {
    sqlite3_reset(s_);
    return false;
  }
  db_.fail(rc, "step " + std::string(sqlite3_sql(s_)).substr(0, 60));
}

// Rolls back unless committed.
class Transaction {
 public:
  explicit Transaction(Db& db) : db_(db) { db_.exec("BEGIN IMMEDIATE"); }
  ~Transaction() {
    db_.reset_all();
    if (!done_) sqlite3_exec(db_.get(), "ROLLBACK", nullptr, nullptr, nullptr);
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  Transaction(Transaction&&) = delete;
  Transaction& operator=(Transaction&&) = delete;
  void commit() {
    db_.reset_all();
    db_.exec("COMMIT");
    done_ = true;
  }

 private:
  Db& db_;
  bool done_ = false;
};

// Resets every cached statement when a store call returns.
struct ResetAll {
  explicit ResetAll(Db& d) : db(d) {}
  ~ResetAll() { db.reset_all(); }
  ResetAll(const ResetAll&) = delete;
  ResetAll& operator=(const ResetAll&) = delete;
  ResetAll(ResetAll&&) = delete;
  ResetAll& operator=(ResetAll&&) = delete;
  Db& db;
};

std::string sqlite_placeholder(int n, bool /*is_int*/) {
  std::string s = std::to_string(n);
  s.insert(s.begin(), '?');  // not "?" + s: GCC 12's -Wrestrict false positive
  return s;
}

// Refuses what is not a healthy SQLite database before anything writes to
// it. Read through the connection's own file handle (SQLite opens the file
// without reading or writing it): a descriptor of its own, opened and
// closed here, would drop every POSIX lock this process holds on the file
// (fcntl locks belong to the process, and any close of the file releases
// them), among them the SHARED lock of another store object in this
// process; without it, another process closing its connection deletes the
// WAL and the -shm file under that object, which then reads the old ones
// for ever (seen in the gateway with two store connections: a put was
// seen, a later delete never).
void check_existing_file(Db& db) {
  sqlite3_file* f = nullptr;
  if (sqlite3_file_control(db.get(), "main", SQLITE_FCNTL_FILE_POINTER, &f) != SQLITE_OK ||
      f == nullptr || f->pMethods == nullptr) {
    throw StoreOpenError(db.where() + ": cannot read the file header; the file was left unchanged");
  }
  sqlite3_int64 size = 0;
  if (f->pMethods->xFileSize(f, &size) != SQLITE_OK) {
    throw StoreOpenError(db.where() + ": cannot read the file size; the file was left unchanged");
  }
  if (size == 0) return;  // an empty (or new) file is a new database
  std::array<char, 16> header{};
  // The 16-byte header string: "SQLite format 3" and a NUL.
  if (size < 100 ||
      f->pMethods->xRead(f, header.data(), static_cast<int>(header.size()), 0) != SQLITE_OK ||
      std::memcmp(header.data(), "SQLite format 3", header.size()) != 0) {
    throw StoreOpenError(db.where() +
                         ": not a SQLite database (bad file header); the file was left unchanged");
  }
}

class SqliteStore final : public ModelStore {
 public:
  SqliteStore(const std::filesystem::path& file, const StoreOptions& options)
      : options_(options), db_(file, options.busy_timeout_ms) {
    check_existing_file(db_);
    try {
      open();
      map_wal_index();
    } catch (const StoreOpenError&) {
      throw;
    } catch (const StoreFailure& e) {
      throw StoreOpenError(e.what());
    }
  }

  api::Result<StoredKey, StoreError> put(const api::TaskModel& model,
                                         std::optional<int> expected_latest) override {
    api::validate(model);
    std::lock_guard lock(mutex_);
    ++own_writes_;
    const ResetAll reset(db_);
    Transaction txn(db_);
    int last = 0;
    {
      auto& s = db_.cached("SELECT last_version FROM model_heads WHERE id = ?1").bind(1, model.id);
      if (s.step()) last = static_cast<int>(s.integer(0));
    }
    const int latest = latest_version(model.id);
    if (expected_latest && *expected_latest != latest)
      return detail::conflict(model.id, *expected_latest, latest);
    const int version = last + 1;
    const auto now =
        std::chrono::floor<std::chrono::milliseconds>(std::chrono::system_clock::now());
    insert(model, version, detail::body_text(model, version), detail::to_us(now));
    hook("commit");
    txn.commit();
    return api::Result<StoredKey, StoreError>::ok({model.id, version, now});
  }

  api::Result<api::TaskModel, StoreError> get(const std::string& id,
                                              std::optional<int> version) override {
    std::lock_guard lock(mutex_);
    const ResetAll reset(db_);
    auto& s =
        version
            ? db_.cached("SELECT body, version FROM models WHERE id = ?1 AND version = ?2")
                  .bind(1, id)
                  .bind(2, static_cast<std::int64_t>(*version))
            : db_.cached(
                     "SELECT body, version FROM models WHERE id = ?1 ORDER BY version DESC LIMIT 1")
                  .bind(1, id);
    if (!s.step())
      return api::Result<api::TaskModel, StoreError>::fail(detail::not_found(id, version));
    const std::string body = s.text(0);
    const int v = static_cast<int>(s.integer(1));
    s.reset();
    return api::Result<api::TaskModel, StoreError>::ok(
        detail::parse_body(body, db_.where(), id, v));
  }

  std::vector<ModelSummary> list(const ModelFilter& filter) override {
    std::lock_guard lock(mutex_);
    const ResetAll reset(db_);
    const auto q = detail::list_query(filter, sqlite_placeholder);
    auto& s = db_.cached(q.sql);
    for (std::size_t i = 0; i < q.params.size(); ++i) s.bind(static_cast<int>(i + 1), q.params[i]);
    std::vector<ModelSummary> out;
    while (s.step()) {
      out.push_back({s.text(0), static_cast<int>(s.integer(1)), s.text(2), s.text(3),
                     detail::from_us(s.integer(4)), static_cast<int>(s.integer(5))});
    }
    return out;
  }

  int remove(const std::string& id, std::optional<int> version) override {
    std::lock_guard lock(mutex_);
    ++own_writes_;
    const ResetAll reset(db_);
    Transaction txn(db_);
    const std::string cond = version ? " WHERE id = ?1 AND version = ?2" : " WHERE id = ?1";
    for (const char* table : {"model_actions", "model_demonstrations", "models"}) {
      auto& s = db_.cached(std::string("DELETE FROM ") + table + cond).bind(1, id);
      if (version) s.bind(2, static_cast<std::int64_t>(*version));
      s.run();
    }
    const int n = sqlite3_changes(db_.get());
    txn.commit();
    return n;
  }

  nlohmann::json export_json() override {
    std::lock_guard lock(mutex_);
    const ResetAll reset(db_);
    detail::ExportBuilder b;
    auto& s = db_.cached("SELECT created_at_us, body FROM models ORDER BY id, version");
    while (s.step()) b.add(s.integer(0), s.text(1));
    return b.finish();
  }

  api::Result<int, StoreError> import_json(const nlohmann::json& doc) override {
    const auto entries = detail::read_import(doc);
    std::lock_guard lock(mutex_);
    ++own_writes_;
    const ResetAll reset(db_);
    Transaction txn(db_);
    int added = 0;
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const auto& e = entries[i];
      auto& s = db_.cached("SELECT body FROM models WHERE id = ?1 AND version = ?2")
                    .bind(1, e.model.id)
                    .bind(2, static_cast<std::int64_t>(e.model.version));
      if (s.step()) {
        const bool same = s.text(0) == e.body;
        s.reset();
        if (same) continue;
        return api::Result<int, StoreError>::fail(
            {StoreErrorKind::kVersionConflict, "models[" + std::to_string(i) + "].model.version",
             "model " + e.model.id + " version " + std::to_string(e.model.version) +
                 " is already stored with a different body"});
      }
      s.reset();
      insert(e.model, e.model.version, e.body, detail::to_us(e.created_at));
      ++added;
    }
    hook("commit");
    txn.commit();
    return api::Result<int, StoreError>::ok(added);
  }

  std::optional<std::uint64_t> change_token() override {
    if (wal_index_ != nullptr) return wal_index_token();  // see map_wal_index()
    std::lock_guard lock(mutex_);
    return change_token_from_pragma();
  }

  int schema_version() override {
    std::lock_guard lock(mutex_);
    const ResetAll reset(db_);
    return user_version();
  }

  [[nodiscard]] std::string describe() const override { return db_.where(); }

 private:
  void hook(std::string_view stage) const {
    if (options_.fault_hook) options_.fault_hook(stage);
  }

  int user_version() {
    auto& s = db_.cached("PRAGMA user_version");
    const int v = s.step() ? static_cast<int>(s.integer(0)) : 0;
    s.reset();
    return v;
  }

  int latest_version(const std::string& id) {
    auto& s = db_.cached("SELECT MAX(version) FROM models WHERE id = ?1").bind(1, id);
    const int v = s.step() && !s.is_null(0) ? static_cast<int>(s.integer(0)) : 0;
    s.reset();
    return v;
  }

  // The rows of one model version, inside the caller's transaction.
  void insert(const api::TaskModel& m, int version, const std::string& body,
              std::int64_t created_us) {
    db_.cached(
           "INSERT INTO models (id, version, name, demonstration_id, created_at_us, n_actions, "
           "body) "
           "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)")
        .bind(1, m.id)
        .bind(2, static_cast<std::int64_t>(version))
        .bind(3, m.name)
        .bind(4, m.provenance.demonstration_id)
        .bind(5, created_us)
        .bind(6, static_cast<std::int64_t>(m.actions.size()))
        .bind(7, body)
        .run();
    hook("model");
    if (schema_ >= 2) insert_index(m, version);
    hook("index");
    db_.cached(
           "INSERT INTO model_heads (id, last_version) VALUES (?1, ?2) "
           "ON CONFLICT (id) DO UPDATE SET last_version = MAX(last_version, excluded.last_version)")
        .bind(1, m.id)
        .bind(2, static_cast<std::int64_t>(version))
        .run();
  }

  void insert_index(const api::TaskModel& m, int version) {
    const auto rows = detail::index_rows(m);
    for (const auto& a : rows.actions) {
      auto& s =
          db_.cached(
                 "INSERT INTO model_actions (id, version, idx, action_symbol, hand, object_label) "
                 "VALUES (?1, ?2, ?3, ?4, ?5, ?6)")
              .bind(1, m.id)
              .bind(2, static_cast<std::int64_t>(version))
              .bind(3, static_cast<std::int64_t>(a.index))
              .bind(4, a.symbol)
              .bind(5, a.hand);
      if (a.object_label) {
        s.bind(6, *a.object_label);
      } else {
        s.bind_null(6);
      }
      s.run();
    }
    for (const auto& d : rows.demonstrations) {
      db_.cached(
             "INSERT INTO model_demonstrations (id, version, demonstration_id) VALUES (?1, ?2, ?3)")
          .bind(1, m.id)
          .bind(2, static_cast<std::int64_t>(version))
          .bind(3, d)
          .run();
    }
  }

  void open() {
    // Read-only checks first: a corrupt file must be refused unchanged.
    try {
      auto& s = db_.cached("PRAGMA quick_check");
      std::string problems;
      while (s.step()) {
        const std::string line = s.text(0);
        if (line != "ok" && problems.size() < 300)
          problems += (problems.empty() ? "" : "; ") + line;
      }
      if (!problems.empty()) {
        throw StoreOpenError(db_.where() + ": the database is corrupt (" + problems +
                             "); the file was left unchanged");
      }
    } catch (const StoreOpenError&) {
      throw;
    } catch (const StoreFailure& e) {
      throw StoreOpenError(std::string("the database is corrupt or not a database: ") + e.what() +
                           "; the file was left unchanged");
    }
    const int target = options_.schema_version > 0 ? options_.schema_version : kStoreSchemaVersion;
    const int found = user_version();
    if (found > kStoreSchemaVersion) {
      throw StoreOpenError(db_.where() + ": schema version " + std::to_string(found) +
                           " was written by a newer pbd (this one knows up to " +
                           std::to_string(kStoreSchemaVersion) + "); the file was left unchanged");
    }
    {
      // Switching takes an exclusive lock, and SQLite answers SQLITE_BUSY at
      // once, without calling the busy handler, while another connection
      // holds the file (seen when three services open one new store at the
      // same moment): retried here for up to busy_timeout_ms.
      const auto give_up =
          std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.busy_timeout_ms);
      std::string mode;
      for (;;) {
        try {
          auto& s = db_.cached("PRAGMA journal_mode = WAL");
          mode = s.step() ? s.text(0) : "";
          s.reset();
          break;
        } catch (const StoreFailure&) {
          if ((sqlite3_errcode(db_.get()) & 0xff) != SQLITE_BUSY ||
              std::chrono::steady_clock::now() >= give_up)
            throw;
          std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
      }
      if (mode != "wal")
        throw StoreOpenError(db_.where() + ": cannot switch to WAL mode (got '" + mode + "')");
    }
    db_.exec("PRAGMA synchronous = NORMAL");
    db_.exec("PRAGMA foreign_keys = ON");
    Transaction txn(db_);
    schema_ = user_version();  // again, under the write lock: another opener may have migrated
    for (int v = schema_ + 1; v <= target; ++v) {
      for (const auto& sql : detail::schema_statements(v, "INTEGER")) db_.exec(sql);
      if (v == 2) backfill_index();
      db_.exec("PRAGMA user_version = " + std::to_string(v));
      schema_ = v;
    }
    txn.commit();
  }

  // Migration to v2: the filter rows of every stored model, from its body.
  void backfill_index() {
    std::vector<std::pair<std::string, int>> keys;
    {
      auto& s = db_.cached("SELECT id, version FROM models");
      while (s.step()) keys.emplace_back(s.text(0), static_cast<int>(s.integer(1)));
    }
    schema_ = 2;
    for (const auto& [id, version] : keys) {
      auto& s = db_.cached("SELECT body FROM models WHERE id = ?1 AND version = ?2")
                    .bind(1, id)
                    .bind(2, static_cast<std::int64_t>(version));
      if (!s.step()) continue;
      const std::string body = s.text(0);
      s.reset();
      insert_index(detail::parse_body(body, db_.where(), id, version), version);
    }
  }

  // The change token from the wal-index header, read without a lock or a
  // system call (the gateway asks on every GET /v1/models/{id}: PRAGMA
  // data_version there, with its read transaction, two fcntl locks and this
  // object's mutex, was about 13 % of the gateway's CPU).
  //
  // The wal-index (the "-shm" file, https://www.sqlite.org/walformat.html)
  // starts with two copies of a 48-byte header, its counters in machine
  // byte order (the salts are the WAL file header's bytes, big-endian, read
  // here as machine words: still a different value after each restart). A
  // committing writer, in any process, writes copy 1, a memory barrier, then
  // copy 0, before its COMMIT returns; a new read transaction reads copy 0,
  // a barrier, copy 1, and trusts them only when they are equal (SQLite's
  // walIndexTryHdr). The same read here gives the guarantee PRAGMA
  // data_version gives: every commit that returned before change_token() was
  // called is reflected in the token. What the token is made of: salt-1,
  // which a WAL restart (the only way back to frame 0) increments, and
  // mxFrame, the last committed frame, which every commit moves forward (a
  // commit appends at least its commit frame). So (salt-1, mxFrame) names
  // one committed state: equal tokens, same data, as long as this connection
  // is open (it holds its SHARED lock on the database, so the WAL is never
  // deleted and started afresh with random salts under it) and salt-1 does
  // not wrap (2^32 WAL restarts). A checkpoint that restarts the WAL moves
  // the token without a change of data: one needless re-read.
  struct WalIndexHeader {
    std::uint32_t version;  // iVersion: 3007000
    std::uint32_t unused;
    std::uint32_t change;  // iChange
    std::uint8_t is_init;
    std::uint8_t big_endian_checksum;
    std::uint16_t page_size;
    std::uint32_t max_frame;  // mxFrame
    std::uint32_t pages;
    std::uint32_t frame_checksum[2];
    std::uint32_t salt[2];
    std::uint32_t checksum[2];
  };
  static_assert(sizeof(WalIndexHeader) == 48, "the wal-index header is 48 bytes");
  static constexpr std::uint32_t kWalIndexVersion = 3007000;
  static constexpr int kWalIndexRegionBytes = 32768;  // SQLite's WALINDEX_PGSZ

  // SQLite's own mapping of the wal-index (region 0), through the VFS's
  // xShmMap on this connection's database file: the memory SQLite's readers
  // and writers use, valid until the connection closes. Left null (tokens
  // then come from PRAGMA data_version) when the VFS has no shared memory or
  // the WAL index lives in heap memory (locking_mode=EXCLUSIVE, which this
  // store never sets: there the file would not be the one SQLite updates).
  void map_wal_index() {
    std::lock_guard lock(mutex_);
    {
      auto& s = db_.cached("PRAGMA locking_mode");
      const std::string mode = s.step() ? s.text(0) : "";
      s.reset();
      if (mode != "normal") return;
    }
    (void)change_token_from_pragma();  // a read transaction: the WAL and its index are open and
                                       // mapped
    sqlite3_file* file = nullptr;
    if (sqlite3_file_control(db_.get(), "main", SQLITE_FCNTL_FILE_POINTER, &file) != SQLITE_OK ||
        file == nullptr || file->pMethods == nullptr || file->pMethods->iVersion < 2 ||
        file->pMethods->xShmMap == nullptr) {
      return;
    }
    void volatile* region = nullptr;
    if (file->pMethods->xShmMap(file, 0, kWalIndexRegionBytes, 0, &region) != SQLITE_OK ||
        region == nullptr)
      return;
    const auto* header = static_cast<const WalIndexHeader*>(const_cast<const void*>(region));
    wal_index_ = header;
    if (!wal_index_token()) wal_index_ = nullptr;  // not a header this code knows
  }

  // nullopt while a commit is writing the header (after a few tries) or if
  // the header is not one of this format: the caller then asks the database.
  [[nodiscard]] std::optional<std::uint64_t> wal_index_token() const {
    constexpr std::size_t kWords = sizeof(WalIndexHeader) / sizeof(std::uint32_t);
    const auto* words = reinterpret_cast<const std::uint32_t*>(wal_index_);
    for (int attempt = 0; attempt < 4; ++attempt) {
      std::array<std::uint32_t, 2 * kWords> copy{};
      // Acquire loads, copy 0 first: copy 1 is then at least as new.
      for (std::size_t i = 0; i < copy.size(); ++i)
        copy[i] = __atomic_load_n(words + i, __ATOMIC_ACQUIRE);
      if (std::memcmp(copy.data(), copy.data() + kWords, sizeof(WalIndexHeader)) != 0) continue;
      WalIndexHeader h{};
      std::memcpy(&h, copy.data(), sizeof h);
      if (h.version != kWalIndexVersion || h.is_init == 0) return std::nullopt;
      return (static_cast<std::uint64_t>(h.salt[0]) << 32) | h.max_frame;
    }
    return std::nullopt;
  }

  // PRAGMA data_version (commits of other connections) and this object's
  // own writes; the caller holds mutex_.
  std::uint64_t change_token_from_pragma() {
    // No ResetAll: every other method leaves all statements reset, so none
    // holds a read snapshot that would make data_version stale, and this
    // one resets its own.
    auto& s = db_.cached("PRAGMA data_version");
    const auto version = s.step() ? static_cast<std::uint64_t>(s.integer(0)) : 0;
    s.reset();
    return (version << 32) | (own_writes_ & 0xffffffffULL);
  }

  StoreOptions options_;
  Db db_;
  std::mutex mutex_;
  std::uint64_t own_writes_ =
      0;  ///< put/remove/import calls of this object (change_token without wal_index_)
  int schema_ = 0;
  const WalIndexHeader* wal_index_ = nullptr;  ///< set once in the constructor
};

}  // namespace

std::unique_ptr<ModelStore> open_sqlite_store(const std::filesystem::path& file,
                                              const StoreOptions& options) {
  return std::make_unique<SqliteStore>(file, options);
}

}  // namespace pbd::store
