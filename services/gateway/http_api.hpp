#pragma once

// The gateway's HTTP/JSON server: pbd's one network API (api/openapi.yaml).
// Kept apart from main.cpp so that no DDS header meets httplib's.

#include <functional>
#include <memory>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>
#include <spdlog/logger.h>

namespace pbd::gateway {

/// Settings of the HTTP server (keys gateway.* in docs/configuration.md).
struct HttpSettings {
  std::string address = "127.0.0.1";  ///< address to bind
  int port = 8080;                    ///< TCP port
  std::size_t body_limit_bytes = 1 << 20;  ///< larger request bodies get HTTP 413
  int threads = 4;                    ///< worker threads
};

/// Produces the body of GET /v1/health (schema HealthReport).
using HealthSource = std::function<nlohmann::json()>;

/// JSON error body: {"error": {"code", "message", "field"}} (schema Error).
nlohmann::json error_body(const std::string& code, const std::string& message,
                          const std::string& field = "");

/// The HTTP server, serving on its own threads between start() and stop().
class HttpApi {
 public:
  HttpApi(HttpSettings settings, HealthSource health, std::shared_ptr<spdlog::logger> log);
  ~HttpApi();
  HttpApi(const HttpApi&) = delete;
  HttpApi& operator=(const HttpApi&) = delete;

  /// Binds the address and starts serving. Throws common::StartupError naming
  /// the address and the config key if it cannot bind (port in use, ...).
  void start();
  /// Stops accepting, finishes requests in flight, joins the threads.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::gateway
