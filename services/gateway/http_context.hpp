#pragma once

// What every route of the gateway's HTTP server shares: the settings, the
// token check, the back ends, the store connection, the route table's
// helpers (scope check, error bodies, 405s) and the server's hooks (body
// limits before routing, "Expect: 100-continue", error and exception
// bodies, the access log and request metrics). The routes themselves live
// in one file per resource (model_routes.cpp, job_routes.cpp,
// plan_routes.cpp, scene_routes.cpp); http_api.cpp puts them in the route
// table. Internal to the HTTP side: gateway_node.cpp never includes this
// header, so no DDS header meets httplib's.

// Eigen (through scene.hpp) before httplib: httplib pulls in <resolv.h>,
// whose `_res` macro breaks Eigen's parameter names (the routes that read
// task models and scenes include Eigen).
#include "pbd/api/scene.hpp"

#include <httplib.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>

#include <spdlog/logger.h>
#include <nlohmann/json.hpp>

#include "auth.hpp"
#include "http_api.hpp"
#include "metrics.hpp"
#include "pbd/store/model_store.hpp"

namespace pbd::gateway {

/// An error a handler throws to answer with `status` and an Error body.
struct HttpError {
  int status;           ///< HTTP status
  std::string code;     ///< Error.code ("not_found", ...)
  std::string message;  ///< Error.message
  std::string field;    ///< Error.field; empty: null
};

/// Answers `status` with `body` as application/json.
void send_json(httplib::Response& res, int status, const nlohmann::json& body);

/// Answers `status` with an Error body (error_body()).
void send_error(httplib::Response& res, int status, const std::string& code,
                const std::string& message, const std::string& field = "");

/// The current time as the API writes it (RFC 3339, UTC).
[[nodiscard]] std::string now_utc();

/// A new resource id: "<prefix>-20261212T214512-3fa9c2d1", sortable by
/// time, unique by the random part.
[[nodiscard]] std::string new_id(const std::string& prefix);

/// The server and the state its routes share. One per HttpApi; the route
/// classes keep a reference to it.
struct HttpContext {
  /// Takes what HttpApi's constructor was given.
  HttpContext(HttpSettings settings, TokenSet tokens, Backends backends,
              std::shared_ptr<spdlog::logger> log);

  using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;

  HttpSettings settings;                ///< as given to HttpApi
  TokenSet tokens;                      ///< the bearer tokens and their scopes
  Backends backends;                    ///< the other services, through gateway_node.cpp
  std::shared_ptr<spdlog::logger> log;  ///< the access log and errors
  Metrics metrics;                      ///< GET /metrics
  httplib::Server server;               ///< serves between HttpApi::start() and stop()
  std::atomic<bool> stopping{false};    ///< set by HttpApi::stop(): event streams end

  // Store connections, opened on first use and again after a failure; each
  // request thread uses one of them. One is enough: the hot path (a model
  // already served, its change token unmoved) takes no store lock. (Two
  // once made a delete by another process unseen for ever: opening the
  // second SQLite store dropped the process's POSIX locks on the file, so
  // the deleting process's close removed the WAL under both; fixed in the
  // store, see check_existing_file in model_store_sqlite.cpp.)
  static constexpr std::size_t kStoreConnections = 1;
  /// A store connection and the number this gateway gave it when it opened
  /// it (1, 2, ...): change tokens of two connections do not compare, so the
  /// versions cache keeps the number with each token.
  struct StoreConnection {
    std::shared_ptr<store::ModelStore> store;  ///< null until opened, and after a failure
    std::uint64_t serial = 0;                  ///< 1 for the first connection opened, ...
  };

  /// This thread's connection slot, in [0, kStoreConnections).
  std::size_t store_slot();
  /// This thread's store connection (kept alive by the pointer while in
  /// use); throws HttpError 503 store_unavailable when it cannot be opened.
  StoreConnection store_connection();
  /// store_connection().store.
  std::shared_ptr<store::ModelStore> model_store() { return store_connection().store; }

  /// Checks the bearer token for `scope`; answers 401/403 and returns false
  /// when it does not pass.
  bool authorize(const httplib::Request& req, httplib::Response& res, Scope scope) const;

  /// Wraps a handler: route name for the metrics, the scope check (0: no
  /// authentication) and HttpError/InputError to JSON.
  Handler wrap(const char* route, unsigned scope, Handler h);

  /// Registers `h` for `method` on `pattern`; other methods get 405 via
  /// add_method_not_allowed().
  void route(const std::string& method, const std::string& pattern, const char* name,
             unsigned scope, Handler h);

  /// Answers every method a pattern does not take with 405. Call after the
  /// last route().
  void add_method_not_allowed();

  /// Sets the server's hooks: body limits before routing, the answer to
  /// "Expect: 100-continue", JSON bodies for errors and exceptions, and the
  /// access log with the request metrics.
  void install_hooks();

 private:
  void install_pre_routing();
  void install_expect_100_continue();
  void install_error_handlers();

  std::mutex store_mu_;
  std::array<StoreConnection, kStoreConnections> stores_;
  std::uint64_t stores_opened_ = 0;  ///< under store_mu_
  std::atomic<std::size_t> next_thread_{0};

  std::map<std::string, std::set<std::string>> allowed_;
  std::map<std::string, const char*> route_names_;
};

}  // namespace pbd::gateway
