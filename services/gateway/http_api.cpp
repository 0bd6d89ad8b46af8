#include "http_api.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <map>
#include <utility>
#include <vector>

#include "http_context.hpp"
#include "job_routes.hpp"
#include "model_routes.hpp"
#include "pbd/common/service.hpp"
#include "plan_routes.hpp"
#include "scene_routes.hpp"

namespace pbd::gateway {

using nlohmann::json;

// The server's state and its routes by resource (one file each); this
// file holds the route table and the server's life (start, stop).
struct HttpApi::Impl {
  Impl(HttpSettings settings, TokenSet tokens, Backends backends,
       std::shared_ptr<spdlog::logger> log)
      : ctx(std::move(settings), std::move(tokens), std::move(backends), std::move(log)) {}

  HttpContext ctx;
  ModelRoutes models{ctx};
  JobRoutes jobs{ctx};
  PlanRoutes plans{ctx};
  SceneRoutes scene{ctx};
  std::thread thread;

  void configure_server();
  void add_routes();
  void add_upload_route();
  void get_metrics(const httplib::Request& req, httplib::Response& res);
};

void HttpApi::Impl::configure_server() {
  auto& srv = ctx.server;
  const int threads = ctx.settings.threads;
  srv.new_task_queue = [threads] { return new httplib::ThreadPool(static_cast<size_t>(threads)); };
  srv.set_payload_max_length(
      std::max(ctx.settings.body_limit_bytes, ctx.settings.upload_limit_bytes));
  // A client may send this many requests on one connection (httplib's
  // default is 5, which makes clients reconnect all the time).
  srv.set_keep_alive_max_count(100);
  // Answers go out at once (httplib's default leaves Nagle on, which with
  // the client's delayed ACK holds each small answer ~40 ms).
  srv.set_tcp_nodelay(true);
}

// The route table: pattern, name for the metrics, scope, handler.
void HttpApi::Impl::add_routes() {
  // httplib tries the patterns in order (std::regex each): the model
  // routes, the ones clients poll most, first. The patterns do not overlap.
  ctx.route("GET", "/v1/models", "/v1/models", kScopeRead,
            [this](const auto& q, auto& r) { models.list_models(q, r); });
  ctx.route("GET", R"(/v1/models/([^/]+))", "/v1/models/{id}", kScopeRead,
            [this](const auto& q, auto& r) { models.get_model(q, r); });
  ctx.route("GET", R"(/v1/models/([^/]+)/versions)", "/v1/models/{id}/versions", kScopeRead,
            [this](const auto& q, auto& r) { models.model_versions(q, r); });
  // Public (no token): health for liveness probes, metrics for the scraper.
  ctx.route("GET", "/v1/health", "/v1/health", 0,
            [this](const httplib::Request&, httplib::Response& res) {
              send_json(res, 200, ctx.backends.health());
            });
  ctx.route("GET", "/metrics", "/metrics", 0,
            [this](const auto& q, auto& r) { get_metrics(q, r); });

  ctx.route("GET", R"(/v1/jobs/([^/]+))", "/v1/jobs/{id}", kScopeRead,
            [this](const auto& q, auto& r) { jobs.get_job(q, r); });
  ctx.route("GET", R"(/v1/jobs/([^/]+)/events)", "/v1/jobs/{id}/events", kScopeRead,
            [this](const auto& q, auto& r) { jobs.job_events(q, r); });
  ctx.route("GET", R"(/v1/jobs/([^/]+)/report)", "/v1/jobs/{id}/report", kScopeRead,
            [](const httplib::Request& req, httplib::Response& res) {
              // Relative links of report.html resolve against ".../report/".
              res.set_redirect(req.path + "/", 301);
            });
  ctx.route("GET", R"(/v1/jobs/([^/]+)/report/(.*))", "/v1/jobs/{id}/report/{path}", kScopeRead,
            [this](const auto& q, auto& r) { jobs.job_report(q, r); });
  ctx.route("POST", "/v1/tasks", "/v1/tasks", kScopeSubmit,
            [this](const auto& q, auto& r) { plans.post_task(q, r); });
  ctx.route("GET", R"(/v1/plans/([^/]+))", "/v1/plans/{id}", kScopeRead,
            [this](const auto& q, auto& r) { plans.get_plan(q, r); });
  ctx.route("GET", "/v1/scene", "/v1/scene", kScopeRead,
            [this](const auto& q, auto& r) { scene.get_scene(q, r); });
  add_upload_route();
  ctx.add_method_not_allowed();
}

// The upload streams through a ContentReader (never whole in memory); a
// POST without a body comes to the plain handler.
void HttpApi::Impl::add_upload_route() {
  ctx.route("POST", "/v1/demonstrations", "/v1/demonstrations", kScopeSubmit,
            [](const httplib::Request&, httplib::Response&) {
              throw HttpError{400, "bad_bundle",
                              "the request body is empty; send the bundle as a .tar", "body"};
            });
  ctx.server.Post("/v1/demonstrations", [this](const httplib::Request& req, httplib::Response& res,
                                               const httplib::ContentReader& reader) {
    bool read = false;
    const httplib::ContentReader counted(
        [&](httplib::ContentReceiver receiver) {
          read = true;
          return reader(std::move(receiver));
        },
        [&](httplib::MultipartContentHeader header, httplib::ContentReceiver receiver) {
          read = true;
          return reader(std::move(header), std::move(receiver));
        });
    auto h = ctx.wrap("/v1/demonstrations", kScopeSubmit,
                      [this, &counted](const httplib::Request& q, httplib::Response& r) {
                        jobs.post_demonstration(q, r, counted);
                      });
    h(req, res);
    // Refused before reading the body: the rest of it is no next request.
    if (!read) res.set_header("Connection", "close");
  });
}

void HttpApi::Impl::get_metrics(const httplib::Request&, httplib::Response& res) {
  std::map<std::string, int> by_state;
  for (const auto& j : ctx.backends.jobs->all()) ++by_state[j.value("state", "unknown")];
  std::vector<std::pair<std::string, bool>> up;
  const json h = ctx.backends.health();
  for (const auto& s : h.at("services"))
    up.emplace_back(s.at("name").get<std::string>(), s.at("up").get<bool>());
  res.status = 200;
  res.set_content(ctx.metrics.render(by_state, up), "text/plain; version=0.0.4; charset=utf-8");
}

HttpApi::HttpApi(HttpSettings settings, TokenSet tokens, Backends backends,
                 std::shared_ptr<spdlog::logger> log)
    : impl_(std::make_unique<Impl>(std::move(settings), std::move(tokens), std::move(backends),
                                   std::move(log))) {
  impl_->configure_server();
  impl_->add_routes();
  impl_->ctx.install_hooks();
}

HttpApi::~HttpApi() { stop(); }

void HttpApi::start() {
  const auto& s = impl_->ctx.settings;
  if (!impl_->ctx.server.bind_to_port(s.address, s.port)) {
    const int err = errno;
    throw common::StartupError(
        "cannot listen on " + s.address + ":" + std::to_string(s.port) + " (" +
        (err != 0 ? std::strerror(err) : "bind failed") +
        "); free the port or set gateway.listen_port / PBD_GATEWAY_LISTEN_PORT");
  }
  impl_->thread = std::thread([this] { impl_->ctx.server.listen_after_bind(); });
  impl_->ctx.log->info("HTTP API on http://{}:{}", s.address, s.port);
}

void HttpApi::stop() {
  if (!impl_->thread.joinable()) return;
  impl_->ctx.stopping = true;
  impl_->ctx.server.stop();
  impl_->thread.join();
}

}  // namespace pbd::gateway
