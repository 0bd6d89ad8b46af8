#include "http_api.hpp"

#include <httplib.h>

#include <cerrno>
#include <cstring>

#include "pbd/common/service.hpp"

namespace pbd::gateway {

namespace {

std::string code_for_status(int status) {
  switch (status) {
    case 400: return "bad_request";
    case 404: return "not_found";
    case 405: return "method_not_allowed";
    case 413: return "payload_too_large";
    case 414: return "uri_too_long";
    case 500: return "internal";
    case 503: return "unavailable";
    default: return status >= 500 ? "internal" : "bad_request";
  }
}

void send_json(httplib::Response& res, int status, const nlohmann::json& body) {
  res.status = status;
  res.set_content(body.dump(), "application/json");
}

}  // namespace

nlohmann::json error_body(const std::string& code, const std::string& message,
                          const std::string& field) {
  nlohmann::json e = {{"code", code}, {"message", message}};
  e["field"] = field.empty() ? nlohmann::json(nullptr) : nlohmann::json(field);
  return {{"error", e}};
}

struct HttpApi::Impl {
  HttpSettings settings;
  HealthSource health;
  std::shared_ptr<spdlog::logger> log;
  httplib::Server server;
  std::thread thread;

  // Registers a GET route and answers every other method on the same path
  // with 405, so that a wrong method is told apart from a wrong path.
  void get(const std::string& path, httplib::Server::Handler handler) {
    server.Get(path, std::move(handler));
    const auto not_allowed = [path](const httplib::Request& req, httplib::Response& res) {
      res.set_header("Allow", "GET");
      send_json(res, 405, error_body("method_not_allowed", req.method + " is not allowed on " + path));
    };
    server.Post(path, not_allowed);
    server.Put(path, not_allowed);
    server.Patch(path, not_allowed);
    server.Delete(path, not_allowed);
  }
};

HttpApi::HttpApi(HttpSettings settings, HealthSource health, std::shared_ptr<spdlog::logger> log)
    : impl_(std::make_unique<Impl>()) {
  impl_->settings = std::move(settings);
  impl_->health = std::move(health);
  impl_->log = std::move(log);
  auto& srv = impl_->server;
  const int threads = impl_->settings.threads;
  srv.new_task_queue = [threads] { return new httplib::ThreadPool(static_cast<size_t>(threads)); };
  srv.set_payload_max_length(impl_->settings.body_limit_bytes);

  impl_->get("/v1/health", [this](const httplib::Request&, httplib::Response& res) {
    send_json(res, 200, impl_->health());
  });

  // Any error response without a body (no route, body over the limit, bad
  // request line) gets the JSON error body of the API.
  srv.set_error_handler(httplib::Server::HandlerWithResponse(
      [](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    std::string message = "HTTP " + std::to_string(res.status);
    if (res.status == 400) message = "malformed HTTP request";
    if (res.status == 404) message = "no route for " + req.method + " " + req.path;
    if (res.status == 413) message = "request body is larger than gateway.body_limit_bytes";
    send_json(res, res.status, error_body(code_for_status(res.status), message));
    return httplib::Server::HandlerResponse::Handled;
  }));
  srv.set_exception_handler([this](const httplib::Request& req, httplib::Response& res,
                                   const std::exception_ptr& ep) {
    std::string what = "unknown error";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    impl_->log->error("{} {}: {}", req.method, req.path, what);
    send_json(res, 500, error_body("internal", what));
  });
  srv.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    impl_->log->info("{} {} {} from {} ({} bytes in, {} out)", req.method, req.path, res.status,
                     req.remote_addr, req.body.size(), res.body.size());
  });
}

HttpApi::~HttpApi() { stop(); }

void HttpApi::start() {
  const auto& s = impl_->settings;
  if (!impl_->server.bind_to_port(s.address, s.port)) {
    const int err = errno;
    throw common::StartupError("cannot listen on " + s.address + ":" + std::to_string(s.port) +
                               " (" + (err != 0 ? std::strerror(err) : "bind failed") +
                               "); free the port or set gateway.listen_port / PBD_GATEWAY_LISTEN_PORT");
  }
  impl_->thread = std::thread([this] { impl_->server.listen_after_bind(); });
  impl_->log->info("HTTP API on http://{}:{}", s.address, s.port);
}

void HttpApi::stop() {
  if (!impl_->thread.joinable()) return;
  impl_->server.stop();
  impl_->thread.join();
}

}  // namespace pbd::gateway
