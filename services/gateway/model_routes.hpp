#pragma once

// GET /v1/models, /v1/models/{id} and /v1/models/{id}/versions: the task
// models, read from the model store directly (no DDS round trip), with the
// caches that make the hot path (a model already served) take no store lock.

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "http_context.hpp"

namespace pbd::gateway {

/// The model routes' handlers and caches.
class ModelRoutes {
 public:
  /// `ctx` must outlive this.
  explicit ModelRoutes(HttpContext& ctx) : ctx_(ctx) {}

  /// GET /v1/models: summaries, filtered and paged by the query.
  void list_models(const httplib::Request& req, httplib::Response& res);
  /// GET /v1/models/{id}[?version=N]: one task model (the latest version by default).
  void get_model(const httplib::Request& req, httplib::Response& res);
  /// GET /v1/models/{id}/versions: every version's summary.
  void model_versions(const httplib::Request& req, httplib::Response& res);

 private:
  /// The stored versions of `id`, ascending (empty: no such model).
  std::vector<int> stored_versions(const HttpContext::StoreConnection& conn, const std::string& id);

  HttpContext& ctx_;

  // Stored versions never change (the store gives out a version once and
  // never overwrites it), so the JSON text of (id, version) is kept. Which
  // versions of an id exist is kept per store connection together with the
  // connection's change token (store::ModelStore::change_token) and the
  // job board's change count, and asked again whenever either moved. The
  // guarantee kept: a request answers with what the store held at some
  // moment after the request arrived, never older, with SQLite (its token
  // reflects every commit that returned before it is read: no window; read
  // from the WAL index in shared memory, no lock, no system call). With
  // PostgreSQL a commit by another process is seen once its notification
  // has reached the store's listening connection (normally well under a
  // millisecond); what a client can have learnt of through this gateway is
  // seen at once all the same: this gateway's own writes (they move its
  // token), and a model a job reports stored (the job's state reaches the
  // job board before any client can read it, and moves its count). Without
  // a token (SQLite while a commit writes its header, PostgreSQL while its
  // listener is lost) the request asks the store. A token is only compared
  // with tokens of the connection it came from (a reconnect after a store
  // failure starts afresh).
  struct KnownVersions {
    std::uint64_t connection = 0;  ///< StoreConnection::serial of the token
    std::uint64_t token = 0;
    std::uint64_t job_changes = 0;  ///< Board::changes() of the job board
    std::vector<int> versions;
  };
  struct VersionsCache {
    std::mutex mu;
    std::map<std::string, KnownVersions> by_id;
  };
  std::array<VersionsCache, HttpContext::kStoreConnections> versions_cache_;

  std::mutex cache_mu_;
  std::map<std::pair<std::string, int>, std::shared_ptr<const std::string>> model_cache_;
  std::size_t model_cache_bytes_ = 0;
  static constexpr std::size_t kModelCacheBytes = 64U << 20;
};

}  // namespace pbd::gateway
