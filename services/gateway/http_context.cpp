#include "http_context.hpp"

#include <chrono>
#include <cstdio>
#include <ctime>
#include <exception>
#include <random>

#include "pbd/api/error.hpp"
#include "pbd/api/model_json.hpp"

namespace pbd::gateway {

using nlohmann::json;

namespace {

std::string code_for_status(int status) {
  switch (status) {
    case 400:
      return "bad_request";
    case 401:
      return "unauthorized";
    case 403:
      return "forbidden";
    case 404:
      return "not_found";
    case 405:
      return "method_not_allowed";
    case 413:
      return "payload_too_large";
    case 414:
      return "uri_too_long";
    case 411:
      return "length_required";
    case 415:
      return "unsupported_media_type";
    case 500:
      return "internal";
    case 503:
      return "unavailable";
    case 504:
      return "timeout";
    default:
      return status >= 500 ? "internal" : "bad_request";
  }
}

/// Start of the request being handled on this thread (set before routing)
/// and the route pattern it matched, for the metrics.
thread_local std::chrono::steady_clock::time_point t_request_start;
thread_local const char* t_route = nullptr;

/// The upload route, which has its own body limit and may come chunked.
bool is_upload(const httplib::Request& req) {
  return req.path == "/v1/demonstrations" && req.method == "POST";
}

}  // namespace

json error_body(const std::string& code, const std::string& message, const std::string& field) {
  json e = {{"code", code}, {"message", message}};
  e["field"] = field.empty() ? json(nullptr) : json(field);
  return {{"error", e}};
}

bool is_terminal_job_state(const std::string& state) {
  return state == "succeeded" || state == "failed";
}

void send_json(httplib::Response& res, int status, const json& body) {
  res.status = status;
  res.set_content(body.dump(), "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& code,
                const std::string& message, const std::string& field) {
  send_json(res, status, error_body(code, message, field));
}

std::string now_utc() { return api::format_utc(std::chrono::system_clock::now()); }

std::string new_id(const std::string& prefix) {
  static std::mutex mu;
  static std::mt19937_64 rng{std::random_device{}()};
  std::uint64_t r = 0;
  {
    std::lock_guard lock(mu);
    r = rng();
  }
  const auto t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s-%04d%02d%02dT%02d%02d%02d-%08llx", prefix.c_str(),
                tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                static_cast<unsigned long long>(r & 0xffffffffULL));
  return buf;
}

HttpContext::HttpContext(HttpSettings settings_in, TokenSet tokens_in, Backends backends_in,
                         std::shared_ptr<spdlog::logger> log_in)
    : settings(std::move(settings_in)),
      tokens(std::move(tokens_in)),
      backends(std::move(backends_in)),
      log(std::move(log_in)) {}

std::size_t HttpContext::store_slot() {
  thread_local const std::size_t slot = next_thread_.fetch_add(1) % kStoreConnections;
  return slot;
}

HttpContext::StoreConnection HttpContext::store_connection() {
  const std::size_t slot = store_slot();
  std::lock_guard lock(store_mu_);
  if (!stores_[slot].store) {
    try {
      stores_[slot].store = store::open_store(settings.store_url);
    } catch (const std::exception& e) {
      throw HttpError{503, "store_unavailable", std::string("model store unavailable: ") + e.what(),
                      ""};
    }
    stores_[slot].serial = ++stores_opened_;
  }
  return stores_[slot];
}

bool HttpContext::authorize(const httplib::Request& req, httplib::Response& res,
                            Scope scope) const {
  std::optional<std::string> header;
  if (req.has_header("Authorization")) header = req.get_header_value("Authorization");
  switch (tokens.check(header, scope)) {
    case AuthOutcome::kOk:
      return true;
    case AuthOutcome::kMissing:
      res.set_header("WWW-Authenticate", "Bearer realm=\"pbd\"");
      send_error(res, 401, "unauthorized", "this route needs 'Authorization: Bearer <token>'",
                 "Authorization");
      return false;
    case AuthOutcome::kInvalidToken:
      res.set_header("WWW-Authenticate", "Bearer realm=\"pbd\", error=\"invalid_token\"");
      send_error(res, 401, "unauthorized", "the bearer token is not known to this gateway",
                 "Authorization");
      return false;
    case AuthOutcome::kMissingScope: {
      const std::string name(scope_name(scope));
      res.set_header("WWW-Authenticate",
                     "Bearer realm=\"pbd\", error=\"insufficient_scope\", scope=\"" + name + "\"");
      send_error(res, 403, "forbidden", "the token lacks the '" + name + "' scope",
                 "Authorization");
      return false;
    }
  }
  return false;
}

HttpContext::Handler HttpContext::wrap(const char* route, unsigned scope, Handler h) {
  return
      [this, route, scope, h = std::move(h)](const httplib::Request& req, httplib::Response& res) {
        t_route = route;
        if (scope != 0 && !authorize(req, res, static_cast<Scope>(scope))) return;
        for (int attempt = 0;; ++attempt) {
          try {
            h(req, res);
          } catch (const HttpError& e) {
            send_error(res, e.status, e.code, e.message, e.field);
          } catch (const api::InputError& e) {
            send_error(res, 400, "bad_request", e.what(), e.field());
          } catch (const store::StoreFailure& e) {
            {
              std::lock_guard lock(store_mu_);
              stores_[store_slot()].store.reset();
            }
            // A connection the store's restart broke fails once: the handlers
            // only read the store before they change anything, so the request
            // is tried again on a new connection before it is a 503.
            if (attempt == 0) {
              res = httplib::Response();
              continue;
            }
            send_error(res, 503, "store_unavailable", e.what());
          }
          return;
        }
      };
}

void HttpContext::route(const std::string& method, const std::string& pattern, const char* name,
                        unsigned scope, Handler h) {
  auto w = wrap(name, scope, std::move(h));
  if (method == "GET") server.Get(pattern, w);
  if (method == "POST") server.Post(pattern, w);
  allowed_[pattern].insert(method);
  route_names_[pattern] = name;
}

void HttpContext::add_method_not_allowed() {
  for (const auto& [pattern, methods] : allowed_) {
    std::string allow;
    for (const auto& m : methods) allow += (allow.empty() ? "" : ", ") + m;
    const char* name = route_names_[pattern];
    const auto not_allowed = [name, allow](const httplib::Request& req, httplib::Response& res) {
      t_route = name;
      res.set_header("Allow", allow);
      send_error(res, 405, "method_not_allowed",
                 req.method + " is not allowed on " + req.path + " (allowed: " + allow + ")");
    };
    if (methods.count("GET") == 0) server.Get(pattern, not_allowed);
    if (methods.count("POST") == 0) server.Post(pattern, not_allowed);
    server.Put(pattern, not_allowed);
    server.Patch(pattern, not_allowed);
    server.Delete(pattern, not_allowed);
  }
}

void HttpContext::install_hooks() {
  install_pre_routing();
  install_expect_100_continue();
  install_error_handlers();
  server.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_request_start).count();
    metrics.observe_request(t_route != nullptr ? t_route : "unmatched", req.method, res.status, s);
    // Every submission and every refusal is an info line; a successful read
    // is a debug line (about 10 % of a read's cost at the rates a client can
    // reach; the reads are counted in pbd_gateway_requests_total).
    const bool read_ok = (req.method == "GET" || req.method == "HEAD") && res.status < 400;
    log->log(read_ok ? spdlog::level::debug : spdlog::level::info,
             "{} {} {} from {} ({} bytes in, {} out)", req.method, req.path, res.status,
             req.remote_addr, req.body.size(), res.body.size());
  });
}

// Before the body is read: the clock for the metrics, and the body limits
// from Content-Length (uploads have their own, larger limit), so that an
// oversized body is refused before it is read.
void HttpContext::install_pre_routing() {
  server.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    t_request_start = std::chrono::steady_clock::now();
    t_route = nullptr;
    // A body without a length is read whole before a handler sees it,
    // bounded only by the upload limit: only the upload (read as a stream,
    // with its own limit) may come chunked.
    if (!is_upload(req) &&
        req.get_header_value("Transfer-Encoding").find("chunked") != std::string::npos) {
      t_route = "unmatched";
      res.set_header("Connection", "close");
      send_error(res, 411, "length_required",
                 "send a Content-Length (chunked bodies are taken by POST /v1/demonstrations only)",
                 "Content-Length");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!req.has_header("Content-Length")) return httplib::Server::HandlerResponse::Unhandled;
    const auto length = std::strtoull(req.get_header_value("Content-Length").c_str(), nullptr, 10);
    const bool upload = is_upload(req);
    const std::size_t limit = upload ? settings.upload_limit_bytes : settings.body_limit_bytes;
    if (length <= limit) return httplib::Server::HandlerResponse::Unhandled;
    t_route = upload ? "/v1/demonstrations" : "unmatched";
    res.set_header("Connection", "close");
    send_error(res, 413, "payload_too_large",
               "request body of " + std::to_string(length) + " bytes is larger than " +
                   (upload ? "gateway.upload_limit_bytes (" : "gateway.body_limit_bytes (") +
                   std::to_string(limit) + ")",
               "body");
    return httplib::Server::HandlerResponse::Handled;
  });
}

// "Expect: 100-continue" (curl sends it for large uploads): refuse an
// upload without the token, of the wrong type or over the limit before
// the client sends the body.
void HttpContext::install_expect_100_continue() {
  server.set_expect_100_continue_handler(
      [this](const httplib::Request& req, httplib::Response& res) {
        t_request_start = std::chrono::steady_clock::now();
        const bool upload = is_upload(req);
        const std::size_t limit = upload ? settings.upload_limit_bytes : settings.body_limit_bytes;
        if (req.has_header("Content-Length") &&
            std::strtoull(req.get_header_value("Content-Length").c_str(), nullptr, 10) > limit) {
          send_error(res, 413, "payload_too_large",
                     std::string("request body is larger than ") +
                         (upload ? "gateway.upload_limit_bytes (" : "gateway.body_limit_bytes (") +
                         std::to_string(limit) + ")",
                     "body");
          res.set_header("Content-Length", std::to_string(res.body.size()));
          return 413;
        }
        if (upload) {
          if (!authorize(req, res, kScopeSubmit)) {
            res.set_header("Content-Length", std::to_string(res.body.size()));
            return res.status;
          }
          if (req.get_header_value("Content-Type").rfind("application/x-tar", 0) != 0) {
            send_error(res, 415, "unsupported_media_type",
                       "a demonstration bundle is uploaded as application/x-tar", "Content-Type");
            res.set_header("Content-Length", std::to_string(res.body.size()));
            return 415;
          }
        }
        return 100;
      });
}

void HttpContext::install_error_handlers() {
  // Any error response without a body (no route, bad request line) gets the
  // JSON error body of the API.
  server.set_error_handler(
      httplib::Server::HandlerWithResponse([](const httplib::Request& req, httplib::Response& res) {
        if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
        std::string message = "HTTP " + std::to_string(res.status);
        if (res.status == 400) message = "malformed HTTP request";
        if (res.status == 404) message = "no route for " + req.method + " " + req.path;
        if (res.status == 413) message = "request body is larger than gateway.body_limit_bytes";
        send_json(res, res.status, error_body(code_for_status(res.status), message));
        return httplib::Server::HandlerResponse::Handled;
      }));
  server.set_exception_handler(
      [this](const httplib::Request& req, httplib::Response& res, const std::exception_ptr& ep) {
        std::string what = "unknown error";
        try {
          if (ep) std::rethrow_exception(ep);
        } catch (const std::exception& e) {
          what = e.what();
        } catch (...) {
        }
        log->error("{} {}: {}", req.method, req.path, what);
        send_json(res, 500, error_body("internal", what));
      });
}

}  // namespace pbd::gateway
