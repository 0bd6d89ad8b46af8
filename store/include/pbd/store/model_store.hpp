#pragma once

// The model store: where pbd keeps task models (with their object and
// behaviour models), versioned. One interface, two back ends: SQLite, the
// embedded default (one file, WAL, schema migrations, transactions), and
// PostgreSQL through libpqxx for several machines. Neither library's headers
// appear here: the factories return the interface.
//
// Every put stores a new version (1, 2, ... per model id); nothing is ever
// overwritten, and a version number is never given out twice for one id,
// even after a delete. Each put, delete and import is one transaction: a
// failure part way leaves nothing half-written. Several store objects (in
// threads or processes, on one or more machines for PostgreSQL) may write
// the same database at once. One store object may be shared by threads (it
// serialises its calls).

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "pbd/api/result.hpp"
#include "pbd/api/task_model.hpp"

namespace pbd::store {

/// A database failure the caller cannot fix by changing its input: the
/// database is unreachable, a statement failed, a stored body does not
/// parse. The message names the back end and the database.
class StoreFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The store could not be opened: not a database, corrupt, written by a
/// newer pbd (schema version too high), or unreachable. For a SQLite file,
/// nothing was written to it.
class StoreOpenError : public StoreFailure {
 public:
  using StoreFailure::StoreFailure;
};

/// Expected failures of store calls.
enum class StoreErrorKind {
  kNotFound = 0,         ///< no such model id or version
  kVersionConflict = 1,  ///< the model's latest version is not the one the caller expected
};

/// An expected failure, with the field it is about ("id", "version", "models[3].version").
struct StoreError {
  StoreErrorKind kind = StoreErrorKind::kNotFound;
  std::string field;
  std::string message;
};

/// What a put stored.
struct StoredKey {
  std::string id;
  int version = 0;
  std::chrono::system_clock::time_point
      created_at{};  ///< when the version was stored (store's clock)
};

/// Filters of list(); unset filters match everything. The action filters
/// (symbol, object label, hand) must all hold for one and the same action.
struct ModelFilter {
  std::optional<api::ActionSymbol> action_symbol;
  /// ObjectModel::label of the object an action manipulates.
  std::optional<std::string> object_label;
  /// An action by this hand; kLeft and kRight also match actions with both hands.
  std::optional<api::ActionHand> hand;
  /// Versions stored strictly after this time.
  std::optional<std::chrono::system_clock::time_point> created_after;
  /// The model's own demonstration or one it was merged from.
  std::optional<std::string> demonstration;
  /// Only this model id (with all_versions: its version history).
  std::optional<std::string> id;
  /// Every version, not only the latest one of each id.
  bool all_versions = false;
  std::size_t limit = 1000;  ///< at most this many rows
  std::size_t offset = 0;    ///< skip this many rows first
};

/// One row of list(), ordered by creation time, then id and version.
struct ModelSummary {
  std::string id;
  int version = 0;
  std::string name;
  std::string demonstration_id;
  std::chrono::system_clock::time_point created_at{};
  int actions = 0;  ///< number of hand actions
};

/// Options of both back ends.
struct StoreOptions {
  /// How long to wait for another writer's lock before failing, ms.
  int busy_timeout_ms = 30000;
  /// Test hook: called with a stage name ("model", "index", "commit") part
  /// way through each write; throwing from it aborts that write (to check
  /// that a failure in the middle leaves nothing half-written). Leave empty.
  std::function<void(std::string_view stage)> fault_hook;
  /// Test hook: migrate the schema only up to this version (0 = latest).
  int schema_version = 0;
};

/// The store interface.
class ModelStore {
 public:
  virtual ~ModelStore() = default;
  ModelStore() = default;
  ModelStore(const ModelStore&) = delete;
  ModelStore& operator=(const ModelStore&) = delete;
  ModelStore(ModelStore&&) = delete;
  ModelStore& operator=(ModelStore&&) = delete;

  /// Stores `model` as the next version of `model.id` (its `version` field
  /// is ignored; the stored body carries the assigned version). With
  /// `expected_latest`, fails with kVersionConflict unless the highest
  /// stored version of the id is that one (0: the id must have none).
  /// Throws api::InputError naming the field for an invalid model
  /// (api::validate), StoreFailure for a database failure.
  virtual api::Result<StoredKey, StoreError> put(
      const api::TaskModel& model, std::optional<int> expected_latest = std::nullopt) = 0;
  /// One version, or the latest one when `version` is nullopt; kNotFound if absent.
  virtual api::Result<api::TaskModel, StoreError> get(
      const std::string& id, std::optional<int> version = std::nullopt) = 0;
  /// Models matching `filter`.
  virtual std::vector<ModelSummary> list(const ModelFilter& filter = {}) = 0;
  /// Deletes one version, or every version of `id` when `version` is
  /// nullopt; returns how many versions were deleted (0 if none matched).
  virtual int remove(const std::string& id, std::optional<int> version = std::nullopt) = 0;
  /// Every version of every model: {"format": "pbd.model_store",
  /// "format_version": 1, "models": [{"created_at": ISO 8601, "model": task model}, ...]}.
  virtual nlohmann::json export_json() = 0;
  /// Imports an export_json() document in one transaction (all or nothing),
  /// keeping ids, versions and creation times. A version that is already
  /// stored with the same body is skipped; with a different body it is a
  /// kVersionConflict naming "models[i].model.version". Returns the number
  /// of versions added. Throws api::InputError naming the JSON path
  /// ("models[2].model.actions[0].hand.value") for a bad document.
  virtual api::Result<int, StoreError> import_json(const nlohmann::json& doc) = 0;
  /// A token that changes whenever what this store object reads may have
  /// changed: a commit to the database by any connection in any process,
  /// this one's included. A reader that got token T, then read, may serve
  /// what it read for as long as later calls return T. Lets a reader cache
  /// what it read (the gateway's model routes). Tokens of two store objects
  /// do not compare. nullopt when the back end cannot tell now: then the
  /// reader must ask the database.
  /// SQLite: every commit that returned before the call is reflected (no
  /// window); read from the WAL index in shared memory, no lock and no
  /// system call (model_store_sqlite.cpp says why that is exact); nullopt
  /// while a commit is writing its header.
  /// PostgreSQL: this object's own commits are reflected at once, another
  /// connection's once its commit notification (NOTIFY pbd_store, sent by a
  /// trigger on `models`) has reached this object's listening connection,
  /// normally well under a millisecond after the commit on one host; one
  /// non-blocking recv, no round trip; nullopt while that connection is
  /// lost (model_store_postgres.cpp).
  [[nodiscard]] virtual std::optional<std::uint64_t> change_token() { return std::nullopt; }
  /// Schema version of the open database (the latest after migration).
  [[nodiscard]] virtual int schema_version() = 0;
  /// "sqlite:<file>" or "postgresql:<host>:<port>/<db>", for messages.
  [[nodiscard]] virtual std::string describe() const = 0;
};

/// Latest schema version of the store's tables (both back ends).
inline constexpr int kStoreSchemaVersion = 3;

/// Opens (creating if absent) a SQLite store in `file`, in WAL mode, and
/// migrates its schema. Throws StoreOpenError, without changing the file,
/// when it is not a SQLite database, fails its integrity check, or has a
/// newer schema than kStoreSchemaVersion.
std::unique_ptr<ModelStore> open_sqlite_store(const std::filesystem::path& file,
                                              const StoreOptions& options = {});

/// Connects to PostgreSQL with a libpq connection string
/// ("host=127.0.0.1 port=5432 dbname=pbd user=pbd") and migrates the
/// schema (concurrent openers are serialised by an advisory lock). Throws
/// StoreOpenError when the server is unreachable or its schema is newer.
std::unique_ptr<ModelStore> open_postgres_store(const std::string& connection,
                                                const StoreOptions& options = {});

/// Opens the store a `store.url` config value names: "sqlite:<file>"
/// (open_sqlite_store) or "postgresql:<libpq connection string>"
/// (open_postgres_store). The one place that parses store URLs: every
/// service that opens the store calls this. Throws api::InputError on
/// `field` (default "store.url") for another scheme or an empty file or
/// connection string, and what the back end's opener throws.
std::unique_ptr<ModelStore> open_store(const std::string& url, const StoreOptions& options = {},
                                       const std::string& field = "store.url");

}  // namespace pbd::store
