#include "http_api.hpp"

// Eigen (through scene.hpp) before httplib: httplib pulls in <resolv.h>,
// whose `_res` macro breaks Eigen's parameter names.
#include "pbd/api/scene.hpp"

#include <httplib.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <mutex>
#include <random>
#include <regex>
#include <set>
#include <sstream>

#include "bundle_intake.hpp"
#include "metrics.hpp"
#include "pbd/api/error.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/api/scene.hpp"
#include "pbd/common/service.hpp"
#include "pbd/store/model_store.hpp"
#include "plan_report.hpp"

namespace pbd::gateway {

namespace fs = std::filesystem;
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

void send_json(httplib::Response& res, int status, const json& body) {
  res.status = status;
  res.set_content(body.dump(), "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& code,
                const std::string& message, const std::string& field = "") {
  send_json(res, status, error_body(code, message, field));
}

/// An error a handler throws to answer with `status` and an Error body.
struct HttpError {
  int status;
  std::string code;
  std::string message;
  std::string field;
};

/// Ids the gateway makes and accepts in paths that name directories.
bool valid_job_id(const std::string& id) {
  static const std::regex kId("[A-Za-z0-9][A-Za-z0-9_.-]{0,63}");
  return std::regex_match(id, kId) && id.find("..") == std::string::npos;
}

std::string now_utc() { return api::format_utc(std::chrono::system_clock::now()); }

/// "job-20261212T214512-3fa9c2d1": sortable by time, unique by the random part.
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

json job_links(const std::string& id) {
  const std::string self = "/v1/jobs/" + id;
  return {{"self", self}, {"events", self + "/events"}, {"report", self + "/report/"}};
}

json with_job_links(json job) {
  job["links"] = job_links(job.at("id").get<std::string>());
  return job;
}

json with_plan_links(json plan) {
  plan["links"] = {{"self", "/v1/plans/" + plan.at("id").get<std::string>()}};
  return plan;
}

json summary_json(const store::ModelSummary& s) {
  return {{"id", s.id},
          {"version", s.version},
          {"name", s.name},
          {"demonstration_id", s.demonstration_id},
          {"created_at", api::format_utc(s.created_at)},
          {"actions", s.actions},
          {"links", {{"self", "/v1/models/" + s.id + "?version=" + std::to_string(s.version)}}}};
}

std::string content_type_for(const fs::path& p) {
  static const std::map<std::string, std::string> kTypes = {{".html", "text/html; charset=utf-8"},
                                                            {".htm", "text/html; charset=utf-8"},
                                                            {".png", "image/png"},
                                                            {".jpg", "image/jpeg"},
                                                            {".jpeg", "image/jpeg"},
                                                            {".svg", "image/svg+xml"},
                                                            {".css", "text/css"},
                                                            {".js", "text/javascript"},
                                                            {".json", "application/json"},
                                                            {".txt", "text/plain; charset=utf-8"},
                                                            {".csv", "text/csv"},
                                                            {".bt", "application/octet-stream"},
                                                            {".ot", "application/octet-stream"}};
  const auto it = kTypes.find(p.extension().string());
  return it == kTypes.end() ? "application/octet-stream" : it->second;
}

/// Start of the request being handled on this thread (set before routing)
/// and the route pattern it matched, for the metrics.
thread_local std::chrono::steady_clock::time_point t_request_start;
thread_local const char* t_route = nullptr;

}  // namespace

json error_body(const std::string& code, const std::string& message, const std::string& field) {
  json e = {{"code", code}, {"message", message}};
  e["field"] = field.empty() ? json(nullptr) : json(field);
  return {{"error", e}};
}

bool is_terminal_job_state(const std::string& state) {
  return state == "succeeded" || state == "failed";
}

struct HttpApi::Impl {
  HttpSettings settings;
  TokenSet tokens;
  Backends backends;
  std::shared_ptr<spdlog::logger> log;
  Metrics metrics;
  httplib::Server server;
  std::thread thread;
  std::atomic<bool> stopping{false};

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
    std::shared_ptr<store::ModelStore> store;
    std::uint64_t serial = 0;
  };
  std::mutex store_mu;
  std::array<StoreConnection, kStoreConnections> stores;
  std::uint64_t stores_opened = 0;  ///< under store_mu
  std::atomic<std::size_t> next_thread{0};

  using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;

  std::size_t store_slot() {
    thread_local const std::size_t slot = next_thread.fetch_add(1) % kStoreConnections;
    return slot;
  }

  /// This thread's store connection (kept alive by the pointer while in use).
  StoreConnection store_connection() {
    const std::size_t slot = store_slot();
    std::lock_guard lock(store_mu);
    if (!stores[slot].store) {
      try {
        stores[slot].store = store::open_store(settings.store_url);
      } catch (const std::exception& e) {
        throw HttpError{503, "store_unavailable",
                        std::string("model store unavailable: ") + e.what(), ""};
      }
      stores[slot].serial = ++stores_opened;
    }
    return stores[slot];
  }
  std::shared_ptr<store::ModelStore> model_store() { return store_connection().store; }

  /// Checks the bearer token for `scope`; answers 401/403 and returns false
  /// when it does not pass.
  bool authorize(const httplib::Request& req, httplib::Response& res, Scope scope) const {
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
        res.set_header(
            "WWW-Authenticate",
            "Bearer realm=\"pbd\", error=\"insufficient_scope\", scope=\"" + name + "\"");
        send_error(res, 403, "forbidden", "the token lacks the '" + name + "' scope",
                   "Authorization");
        return false;
      }
    }
    return false;
  }

  /// Wraps a handler: route name for the metrics, the scope check (0: no
  /// authentication) and HttpError/InputError to JSON.
  Handler wrap(const char* route, unsigned scope, Handler h) {
    return [this, route, scope, h = std::move(h)](const httplib::Request& req,
                                                  httplib::Response& res) {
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
            std::lock_guard lock(store_mu);
            stores[store_slot()].store.reset();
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

  /// Registers `h` for `method` on `pattern`; other methods get 405 via allow().
  void route(const std::string& method, const std::string& pattern, const char* name,
             unsigned scope, Handler h) {
    auto w = wrap(name, scope, std::move(h));
    if (method == "GET") server.Get(pattern, w);
    if (method == "POST") server.Post(pattern, w);
    allowed[pattern].insert(method);
    route_names[pattern] = name;
  }
  std::map<std::string, std::set<std::string>> allowed;
  std::map<std::string, const char*> route_names;

  /// Answers every method a pattern does not take with 405.
  void add_method_not_allowed() {
    for (const auto& [pattern, methods] : allowed) {
      std::string allow;
      for (const auto& m : methods) allow += (allow.empty() ? "" : ", ") + m;
      const char* name = route_names[pattern];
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

  // ---- routes -------------------------------------------------------------

  void get_job(const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    const auto job = backends.jobs->get(id);
    if (!job) throw HttpError{404, "not_found", "no job '" + id + "'", "id"};
    send_json(res, 200, with_job_links(job->doc));
  }

  void job_events(const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    if (!backends.jobs->get(id)) throw HttpError{404, "not_found", "no job '" + id + "'", "id"};
    res.set_header("Cache-Control", "no-cache");
    // One event per change of the job; a comment line every 15 s keeps
    // proxies from closing an idle stream; the stream ends after the job
    // reached succeeded or failed, or when the gateway stops.
    auto seen = std::make_shared<std::uint64_t>(0);
    auto idle = std::make_shared<int>(0);
    res.set_chunked_content_provider(
        "text/event-stream", [this, id, seen, idle](std::size_t, httplib::DataSink& sink) {
          if (stopping.load()) return false;
          const auto rev = backends.jobs->wait_newer(id, *seen, std::chrono::milliseconds(1000));
          if (!rev) {
            if (stopping.load() || !backends.jobs->get(id)) {
              sink.done();
              return true;
            }
            if (++*idle >= 15) {
              *idle = 0;
              const std::string ping = ": keep-alive\n\n";
              if (!sink.write(ping.data(), ping.size())) return false;
            }
            return sink.is_writable();
          }
          *idle = 0;
          *seen = rev->revision;
          const json job = with_job_links(rev->doc);
          const std::string event =
              "id: " + std::to_string(rev->revision) + "\nevent: job\ndata: " + job.dump() + "\n\n";
          if (!sink.write(event.data(), event.size())) return false;
          if (is_terminal_job_state(job.value("state", ""))) sink.done();
          return true;
        });
  }

  void job_report(const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    const std::string rel = req.matches.size() > 2 ? std::string(req.matches[2]) : "";
    if (!valid_job_id(id)) throw HttpError{404, "not_found", "no job '" + id + "'", "id"};
    // Only plain relative names below the job directory: each component of
    // [A-Za-z0-9_.-] not starting with '.', so no "..", no hidden files, no
    // absolute path; and the resolved path (symlinks followed) must still
    // lie inside the job directory.
    static const std::regex kPart("[A-Za-z0-9_-][A-Za-z0-9_.-]{0,127}");
    fs::path file = rel.empty() ? fs::path("report.html") : fs::path();
    if (!rel.empty()) {
      std::stringstream parts(rel);
      std::string part;
      int n = 0;
      while (std::getline(parts, part, '/')) {
        if (!std::regex_match(part, kPart) || ++n > 8) {
          throw HttpError{404, "not_found", "no report file '" + rel + "'", "path"};
        }
        file /= part;
      }
    }
    const fs::path dir = settings.jobs_dir / id;
    std::error_code ec;
    const fs::path root = fs::canonical(dir, ec);
    if (ec) {
      if (!backends.jobs->get(id)) throw HttpError{404, "not_found", "no job '" + id + "'", "id"};
      throw HttpError{404, "not_found", "job '" + id + "' has no report yet", "id"};
    }
    const fs::path target = fs::canonical(root / file, ec);
    const auto [end, _] = std::mismatch(root.begin(), root.end(), target.begin(), target.end());
    if (ec || end != root.end() || !fs::is_regular_file(target)) {
      if (rel.empty())
        throw HttpError{404, "not_found", "job '" + id + "' has no report yet", "id"};
      throw HttpError{404, "not_found", "no report file '" + rel + "'", "path"};
    }
    std::ifstream in(target, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    std::string body = ss.str();
    // The page itself gets the plans made from the job's model since it
    // was written (learning writes it before any plan exists).
    if (file == fs::path("report.html")) {
      const auto job = backends.jobs->get(id);
      const json& model = job ? job->doc.value("model", json()) : json();
      if (model.is_object()) {
        body = insert_before_body_end(
            std::move(body),
            plans_section_html(plans_of_model(backends.plans->all(), model.value("id", ""),
                                              model.value("version", 0))));
        res.set_header("Cache-Control", "no-cache");
      }
    }
    res.status = 200;
    res.set_header("X-Content-Type-Options", "nosniff");
    res.set_content(body, content_type_for(target));
  }

  void post_demonstration(const httplib::Request& req, httplib::Response& res,
                          const httplib::ContentReader& reader) {
    const std::string type = req.get_header_value("Content-Type");
    if (type.rfind("application/x-tar", 0) != 0) {
      throw HttpError{
          415, "unsupported_media_type",
          "a demonstration bundle is uploaded as 'Content-Type: application/x-tar', not '" + type +
              "'",
          "Content-Type"};
    }
    double rate = settings.job_rate;
    if (req.has_param("rate")) {
      const std::string text = req.get_param_value("rate");
      char* end = nullptr;
      rate = std::strtod(text.c_str(), &end);
      if (text.empty() || *end != '\0' || !std::isfinite(rate) || rate < 0 || rate > 1000) {
        throw HttpError{
            400, "bad_request",
            "rate must be a number in [0, 1000] (0: as fast as possible), not '" + text + "'",
            "rate"};
      }
    }
    const std::string id = new_id("job");
    const fs::path job_dir = settings.jobs_dir / id;
    fs::create_directories(job_dir);
    // Whatever goes wrong before the job is handed over, nothing stays.
    struct Cleanup {
      fs::path dir;
      bool keep = false;
      ~Cleanup() {
        std::error_code ec;
        if (!keep) fs::remove_all(dir, ec);
      }
    } cleanup{job_dir};

    const fs::path tar = job_dir / "upload.tar";
    std::size_t received = 0;
    bool too_large = false;
    bool write_failed = false;
    {
      std::ofstream out(tar, std::ios::binary);
      const bool ok = reader([&](const char* data, std::size_t len) {
        received += len;
        if (received > settings.upload_limit_bytes) {
          too_large = true;
          return false;
        }
        out.write(data, static_cast<std::streamsize>(len));
        if (!out) {
          write_failed = true;
          return false;
        }
        return true;
      });
      if (too_large) {
        res.set_header("Connection", "close");
        throw HttpError{413, "payload_too_large",
                        "the bundle is larger than gateway.upload_limit_bytes (" +
                            std::to_string(settings.upload_limit_bytes) + " bytes)",
                        "body"};
      }
      if (write_failed)
        throw HttpError{500, "internal", "cannot write the upload under " + job_dir.string(), ""};
      if (!ok)
        throw HttpError{400, "bad_request",
                        "the upload ended early (" + std::to_string(received) + " bytes read)",
                        "body"};
    }
    metrics.add_upload_bytes(static_cast<double>(received));
    if (received == 0)
      throw HttpError{400, "bad_bundle", "the request body is empty; send the bundle as a .tar",
                      "body"};

    auto checked = unpack_and_validate(tar, job_dir / "bundle", settings.upload_limit_bytes);
    fs::remove(tar);
    if (!checked)
      throw HttpError{400, "bad_bundle", checked.error().message, checked.error().field};
    const fs::path bundle_root = checked.value().root;

    json job = {{"id", id},
                {"state", "queued"},
                {"progress", 0.0},
                {"stage", "bundle accepted; handing it to pbd-learning"},
                {"message", ""},
                {"model", nullptr},
                {"detail", {{"bundle", checked.value().summary}, {"bytes", received}}},
                {"updated_at", now_utc()},
                {"learning_alive", true}};
    // On the board before the call: learning may publish the job's first
    // status before its reply arrives, and that status must win.
    backends.jobs->put(id, job);
    const auto out =
        backends.start_job(StartJobArgs{id, fs::absolute(bundle_root), fs::absolute(job_dir), rate},
                           settings.start_job_timeout);
    switch (out.kind) {
      case CallOutcome::Kind::kOk: {
        cleanup.keep = true;
        res.set_header("Location", "/v1/jobs/" + id);
        send_json(res, 202, with_job_links(backends.jobs->get(id)->doc));
        return;
      }
      case CallOutcome::Kind::kTimeout:
        // pbd-learning may still take the job: keep it, say so.
        cleanup.keep = true;
        throw HttpError{
            504, "timeout",
            out.message + "; job '" + id + "' may still start (GET /v1/jobs/" + id + ")", ""};
      case CallOutcome::Kind::kRejected:
        backends.jobs->erase(id);
        throw HttpError{400, "bad_bundle", "pbd-learning refused the job: " + out.message,
                        out.field};
      case CallOutcome::Kind::kUnavailable:
        backends.jobs->erase(id);
        throw HttpError{503, "unavailable", "pbd-learning is not running: " + out.message, ""};
      case CallOutcome::Kind::kInternal:
        backends.jobs->erase(id);
        throw HttpError{502, "upstream_error",
                        "pbd-learning failed to start the job: " + out.message, out.field};
    }
  }

  void list_models(const httplib::Request& req, httplib::Response& res) {
    static const std::set<std::string> kKnown = {"action",        "object",        "hand",
                                                 "created_after", "demonstration", "all_versions",
                                                 "limit",         "offset"};
    for (const auto& [k, v] : req.params) {
      if (kKnown.count(k) == 0) {
        throw HttpError{400, "bad_request",
                        "unknown query parameter '" + k +
                            "'; known: action, object, hand, created_after, demonstration, "
                            "all_versions, limit, offset",
                        k};
      }
    }
    store::ModelFilter f;
    f.limit = 100;
    const auto param = [&](const char* k) -> std::optional<std::string> {
      if (!req.has_param(k)) return std::nullopt;
      return req.get_param_value(k);
    };
    if (auto v = param("action")) {
      f.action_symbol = api::action_symbol_from_string(*v);
      if (!f.action_symbol) {
        throw HttpError{
            400, "bad_request",
            "action '" + *v +
                "' is not one of power_grasp, precision_grasp, release, pour, hand_over",
            "action"};
      }
    }
    if (auto v = param("object")) f.object_label = *v;
    if (auto v = param("hand")) {
      if (*v == "left")
        f.hand = api::ActionHand::kLeft;
      else if (*v == "right")
        f.hand = api::ActionHand::kRight;
      else if (*v == "both")
        f.hand = api::ActionHand::kBoth;
      else
        throw HttpError{400, "bad_request", "hand '" + *v + "' is not one of left, right, both",
                        "hand"};
    }
    if (auto v = param("created_after")) f.created_after = api::parse_utc(*v, "created_after");
    if (auto v = param("demonstration")) f.demonstration = *v;
    if (auto v = param("all_versions")) {
      if (*v != "true" && *v != "false")
        throw HttpError{400, "bad_request", "all_versions must be true or false", "all_versions"};
      f.all_versions = *v == "true";
    }
    const auto count = [&](const char* k, std::size_t lo, std::size_t hi, std::size_t& out) {
      if (auto v = param(k)) {
        char* end = nullptr;
        const long long n = std::strtoll(v->c_str(), &end, 10);
        if (v->empty() || *end != '\0' || n < static_cast<long long>(lo) ||
            n > static_cast<long long>(hi)) {
          throw HttpError{400, "bad_request",
                          std::string(k) + " must be an integer in [" + std::to_string(lo) + ", " +
                              std::to_string(hi) + "], not '" + *v + "'",
                          k};
        }
        out = static_cast<std::size_t>(n);
      }
    };
    count("limit", 1, 1000, f.limit);
    count("offset", 0, 1'000'000'000, f.offset);
    json models = json::array();
    for (const auto& s : model_store()->list(f)) models.push_back(summary_json(s));
    send_json(res, 200, {{"models", models}, {"limit", f.limit}, {"offset", f.offset}});
  }

  std::optional<int> version_param(const httplib::Request& req) {
    if (!req.has_param("version")) return std::nullopt;
    const std::string v = req.get_param_value("version");
    char* end = nullptr;
    const long n = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || n < 1 || n > 1'000'000'000) {
      throw HttpError{400, "bad_request", "version must be a positive integer, not '" + v + "'",
                      "version"};
    }
    return static_cast<int>(n);
  }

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
  std::array<VersionsCache, kStoreConnections> versions_cache;

  /// The stored versions of `id`, ascending (empty: no such model).
  std::vector<int> stored_versions(const StoreConnection& conn, const std::string& id) {
    auto& cache = versions_cache[store_slot()];
    // Both before the query: a change in between moves them again.
    const std::uint64_t job_changes = backends.jobs != nullptr ? backends.jobs->changes() : 0;
    const auto token = conn.store->change_token();
    if (token) {
      std::lock_guard lock(cache.mu);
      if (auto it = cache.by_id.find(id); it != cache.by_id.end() && it->second.token == *token &&
                                          it->second.connection == conn.serial &&
                                          it->second.job_changes == job_changes) {
        return it->second.versions;
      }
    }
    store::ModelFilter f;
    f.id = id;
    f.all_versions = true;
    std::vector<int> versions;
    for (const auto& r : conn.store->list(f)) versions.push_back(r.version);
    std::sort(versions.begin(), versions.end());
    if (token) {
      std::lock_guard lock(cache.mu);
      if (cache.by_id.size() > 10000) cache.by_id.clear();
      cache.by_id[id] = {conn.serial, *token, job_changes, versions};
    }
    return versions;
  }

  std::mutex cache_mu;
  std::map<std::pair<std::string, int>, std::shared_ptr<const std::string>> model_cache;
  std::size_t model_cache_bytes = 0;
  static constexpr std::size_t kModelCacheBytes = 64U << 20;

  void get_model(const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    for (const auto& [k, v] : req.params) {
      if (k != "version")
        throw HttpError{400, "bad_request", "unknown query parameter '" + k + "'; known: version",
                        k};
    }
    const auto version = version_param(req);
    const auto conn = store_connection();
    const auto versions = stored_versions(conn, id);
    if (versions.empty()) throw HttpError{404, "not_found", "no model '" + id + "'", "id"};
    int found = versions.back();
    if (version) {
      if (!std::binary_search(versions.begin(), versions.end(), *version)) {
        throw HttpError{404, "not_found",
                        "model '" + id + "' has no version " + std::to_string(*version), "version"};
      }
      found = *version;
    }
    const auto key = std::make_pair(id, found);
    std::shared_ptr<const std::string> text;
    {
      std::lock_guard lock(cache_mu);
      if (auto it = model_cache.find(key); it != model_cache.end()) text = it->second;
    }
    if (!text) {
      auto got = conn.store->get(id, found);
      if (!got) {
        const auto& e = got.error();  // deleted between the two calls
        throw HttpError{404, "not_found", e.message, e.field.empty() ? "id" : e.field};
      }
      text = std::make_shared<const std::string>(api::to_json(got.value()).dump());
      std::lock_guard lock(cache_mu);
      if (model_cache_bytes + text->size() > kModelCacheBytes) {
        model_cache.clear();
        model_cache_bytes = 0;
      }
      if (model_cache.emplace(key, text).second) model_cache_bytes += text->size();
    }
    res.status = 200;
    res.set_content(*text, "application/json");
  }

  void model_versions(const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    store::ModelFilter f;
    f.id = id;
    f.all_versions = true;
    json versions = json::array();
    for (const auto& s : model_store()->list(f)) versions.push_back(summary_json(s));
    if (versions.empty()) throw HttpError{404, "not_found", "no model '" + id + "'", "id"};
    send_json(res, 200, {{"id", id}, {"versions", versions}});
  }

  /// Reads a JSON request body (bounded by gateway.body_limit_bytes before
  /// routing); a syntax error is a 400 on "body".
  static json json_body(const httplib::Request& req) {
    const std::string type = req.get_header_value("Content-Type");
    if (type.rfind("application/json", 0) != 0) {
      throw HttpError{415, "unsupported_media_type",
                      "send 'Content-Type: application/json', not '" + type + "'", "Content-Type"};
    }
    try {
      return json::parse(req.body);
    } catch (const json::parse_error& e) {
      throw HttpError{400, "bad_request", std::string("the body is not JSON: ") + e.what(), "body"};
    }
  }

  void post_task(const httplib::Request& req, httplib::Response& res) {
    const json body = json_body(req);
    if (!body.is_object())
      throw HttpError{400, "bad_request", "the body must be a JSON object", "body"};
    for (const auto& [k, v] : body.items()) {
      if (k != "model_id" && k != "version" && k != "model" && k != "scene") {
        throw HttpError{400, "bad_request",
                        "unknown field '" + k + "'; known: model_id, version, model, scene", k};
      }
    }
    const bool by_id = body.contains("model_id");
    const bool inline_model = body.contains("model");
    if (by_id == inline_model) {
      throw HttpError{400, "bad_request",
                      "give exactly one of model_id (a stored model) and model (a task model)",
                      "model_id"};
    }
    json request;
    if (by_id) {
      const auto& id = body.at("model_id");
      if (!id.is_string() || id.get<std::string>().empty()) {
        throw HttpError{400, "bad_request", "model_id must be a non-empty string", "model_id"};
      }
      std::optional<int> version;
      if (body.contains("version")) {
        const auto& v = body.at("version");
        if (!v.is_number_integer() || v.get<long long>() < 1) {
          throw HttpError{400, "bad_request", "version must be a positive integer", "version"};
        }
        version = v.get<int>();
      }
      // The gateway reads the same store motion does: an unknown model is
      // told here, without a round trip.
      auto got = model_store()->get(id.get<std::string>(), version);
      if (!got) {
        throw HttpError{400, "unknown_model", got.error().message,
                        got.error().field == "version" ? "version" : "model_id"};
      }
      request["model_id"] = id;
      if (version) request["version"] = *version;
    } else {
      if (body.contains("version"))
        throw HttpError{400, "bad_request", "version goes with model_id only", "version"};
      try {
        request["model"] = api::to_json(api::task_model_from_json(body.at("model")));
      } catch (const api::InputError& e) {
        throw HttpError{400, "bad_model", e.what(),
                        e.field().empty() ? "model" : "model." + e.field()};
      }
    }
    if (!body.contains("scene"))
      throw HttpError{400, "bad_request", "scene is missing: \"current\" or a scene description",
                      "scene"};
    const auto& scene = body.at("scene");
    if (scene.is_string()) {
      if (scene != "current")
        throw HttpError{400, "bad_request", "scene must be \"current\" or a scene description",
                        "scene"};
      request["scene"] = "current";
    } else {
      try {
        request["scene"] = api::to_json(api::scene_from_json(scene, "scene"));
      } catch (const api::InputError& e) {
        throw HttpError{400, "bad_scene", e.what(), e.field().empty() ? "scene" : e.field()};
      }
    }

    const std::string plan_id = new_id("plan");
    backends.plans->put(plan_id, {{"id", plan_id},
                                  {"state", "planning"},
                                  {"plan", nullptr},
                                  {"error", nullptr},
                                  {"request", request},
                                  {"updated_at", now_utc()}});
    const auto out = backends.plan_task(plan_id, request.dump(), settings.plan_timeout);
    const auto fail = [&](int status, const std::string& code, const std::string& message,
                          const std::string& field) {
      backends.plans->put(plan_id, {{"id", plan_id},
                                    {"state", "failed"},
                                    {"plan", nullptr},
                                    {"error", error_body(code, message, field).at("error")},
                                    {"request", request},
                                    {"updated_at", now_utc()}});
      throw HttpError{status, code, message, field};
    };
    switch (out.kind) {
      case CallOutcome::Kind::kOk: {
        json plan = json::parse(out.body, nullptr, false);
        if (plan.is_discarded())
          fail(502, "upstream_error", "pbd-motion answered a plan that is not JSON", "");
        json resource = {{"id", plan_id},    {"state", "planned"}, {"plan", plan},
                         {"error", nullptr}, {"request", request}, {"updated_at", now_utc()}};
        backends.plans->put(plan_id, resource);
        res.set_header("Location", "/v1/plans/" + plan_id);
        send_json(res, 201, with_plan_links(resource));
        return;
      }
      case CallOutcome::Kind::kRejected:
        fail(422, "bad_task", out.message, out.field);
        return;
      case CallOutcome::Kind::kInternal:
        fail(502, "upstream_error", "pbd-motion failed: " + out.message, out.field);
        return;
      case CallOutcome::Kind::kUnavailable:
        fail(503, "unavailable", "pbd-motion is not running: " + out.message, "");
        return;
      case CallOutcome::Kind::kTimeout:
        fail(504, "timeout", out.message, "");
        return;
    }
  }

  void get_plan(const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    const auto plan = backends.plans->get(id);
    if (!plan) throw HttpError{404, "not_found", "no plan '" + id + "'", "id"};
    send_json(res, 200, with_plan_links(plan->doc));
  }

  void get_scene(const httplib::Request&, httplib::Response& res) {
    const auto scene = backends.scene->get("current");
    if (!scene) throw HttpError{404, "not_found", "pbd-perception has published no scene yet", ""};
    send_json(res, 200, scene->doc);
  }

  void get_metrics(const httplib::Request&, httplib::Response& res) {
    std::map<std::string, int> by_state;
    for (const auto& j : backends.jobs->all()) ++by_state[j.value("state", "unknown")];
    std::vector<std::pair<std::string, bool>> up;
    const json h = backends.health();
    for (const auto& s : h.at("services"))
      up.emplace_back(s.at("name").get<std::string>(), s.at("up").get<bool>());
    res.status = 200;
    res.set_content(metrics.render(by_state, up), "text/plain; version=0.0.4; charset=utf-8");
  }
};

HttpApi::HttpApi(HttpSettings settings, TokenSet tokens, Backends backends,
                 std::shared_ptr<spdlog::logger> log)
    : impl_(std::make_unique<Impl>()) {
  auto& im = *impl_;
  im.settings = std::move(settings);
  im.tokens = std::move(tokens);
  im.backends = std::move(backends);
  im.log = std::move(log);
  auto& srv = im.server;
  const int threads = im.settings.threads;
  srv.new_task_queue = [threads] { return new httplib::ThreadPool(static_cast<size_t>(threads)); };
  srv.set_payload_max_length(
      std::max(im.settings.body_limit_bytes, im.settings.upload_limit_bytes));
  // A client may send this many requests on one connection (httplib's
  // default is 5, which makes clients reconnect all the time).
  srv.set_keep_alive_max_count(100);
  // Answers go out at once (httplib's default leaves Nagle on, which with
  // the client's delayed ACK holds each small answer ~40 ms).
  srv.set_tcp_nodelay(true);

  Impl* p = impl_.get();
  // httplib tries the patterns in order (std::regex each): the model
  // routes, the ones clients poll most, first. The patterns do not overlap.
  im.route("GET", "/v1/models", "/v1/models", kScopeRead,
           [p](const auto& q, auto& r) { p->list_models(q, r); });
  im.route("GET", R"(/v1/models/([^/]+))", "/v1/models/{id}", kScopeRead,
           [p](const auto& q, auto& r) { p->get_model(q, r); });
  im.route("GET", R"(/v1/models/([^/]+)/versions)", "/v1/models/{id}/versions", kScopeRead,
           [p](const auto& q, auto& r) { p->model_versions(q, r); });
  // Public (no token): health for liveness probes, metrics for the scraper.
  im.route("GET", "/v1/health", "/v1/health", 0,
           [p](const httplib::Request&, httplib::Response& res) {
             send_json(res, 200, p->backends.health());
           });
  im.route("GET", "/metrics", "/metrics", 0, [p](const auto& q, auto& r) { p->get_metrics(q, r); });

  im.route("GET", R"(/v1/jobs/([^/]+))", "/v1/jobs/{id}", kScopeRead,
           [p](const auto& q, auto& r) { p->get_job(q, r); });
  im.route("GET", R"(/v1/jobs/([^/]+)/events)", "/v1/jobs/{id}/events", kScopeRead,
           [p](const auto& q, auto& r) { p->job_events(q, r); });
  im.route("GET", R"(/v1/jobs/([^/]+)/report)", "/v1/jobs/{id}/report", kScopeRead,
           [](const httplib::Request& req, httplib::Response& res) {
             // Relative links of report.html resolve against ".../report/".
             res.set_redirect(req.path + "/", 301);
           });
  im.route("GET", R"(/v1/jobs/([^/]+)/report/(.*))", "/v1/jobs/{id}/report/{path}", kScopeRead,
           [p](const auto& q, auto& r) { p->job_report(q, r); });
  im.route("POST", "/v1/tasks", "/v1/tasks", kScopeSubmit,
           [p](const auto& q, auto& r) { p->post_task(q, r); });
  im.route("GET", R"(/v1/plans/([^/]+))", "/v1/plans/{id}", kScopeRead,
           [p](const auto& q, auto& r) { p->get_plan(q, r); });
  im.route("GET", "/v1/scene", "/v1/scene", kScopeRead,
           [p](const auto& q, auto& r) { p->get_scene(q, r); });

  // The upload streams through a ContentReader (never whole in memory); a
  // POST without a body comes to the plain handler.
  im.route("POST", "/v1/demonstrations", "/v1/demonstrations", kScopeSubmit,
           [](const httplib::Request&, httplib::Response&) {
             throw HttpError{400, "bad_bundle",
                             "the request body is empty; send the bundle as a .tar", "body"};
           });
  srv.Post("/v1/demonstrations", [p](const httplib::Request& req, httplib::Response& res,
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
    auto h = p->wrap("/v1/demonstrations", kScopeSubmit,
                     [p, &counted](const httplib::Request& q, httplib::Response& r) {
                       p->post_demonstration(q, r, counted);
                     });
    h(req, res);
    // Refused before reading the body: the rest of it is no next request.
    if (!read) res.set_header("Connection", "close");
  });
  im.add_method_not_allowed();

  // Before the body is read: the clock for the metrics, and the body limits
  // from Content-Length (uploads have their own, larger limit), so that an
  // oversized body is refused before it is read.
  srv.set_pre_routing_handler([p](const httplib::Request& req, httplib::Response& res) {
    t_request_start = std::chrono::steady_clock::now();
    t_route = nullptr;
    const bool upload_route = req.path == "/v1/demonstrations" && req.method == "POST";
    // A body without a length is read whole before a handler sees it,
    // bounded only by the upload limit: only the upload (read as a stream,
    // with its own limit) may come chunked.
    if (!upload_route &&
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
    const bool upload = req.path == "/v1/demonstrations" && req.method == "POST";
    const std::size_t limit =
        upload ? p->settings.upload_limit_bytes : p->settings.body_limit_bytes;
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

  // "Expect: 100-continue" (curl sends it for large uploads): refuse an
  // upload without the token, of the wrong type or over the limit before
  // the client sends the body.
  srv.set_expect_100_continue_handler([p](const httplib::Request& req, httplib::Response& res) {
    t_request_start = std::chrono::steady_clock::now();
    const bool upload = req.path == "/v1/demonstrations" && req.method == "POST";
    const std::size_t limit =
        upload ? p->settings.upload_limit_bytes : p->settings.body_limit_bytes;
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
      if (!p->authorize(req, res, kScopeSubmit)) {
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

  // Any error response without a body (no route, bad request line) gets the
  // JSON error body of the API.
  srv.set_error_handler(
      httplib::Server::HandlerWithResponse([](const httplib::Request& req, httplib::Response& res) {
        if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
        std::string message = "HTTP " + std::to_string(res.status);
        if (res.status == 400) message = "malformed HTTP request";
        if (res.status == 404) message = "no route for " + req.method + " " + req.path;
        if (res.status == 413) message = "request body is larger than gateway.body_limit_bytes";
        send_json(res, res.status, error_body(code_for_status(res.status), message));
        return httplib::Server::HandlerResponse::Handled;
      }));
  srv.set_exception_handler(
      [p](const httplib::Request& req, httplib::Response& res, const std::exception_ptr& ep) {
        std::string what = "unknown error";
        try {
          if (ep) std::rethrow_exception(ep);
        } catch (const std::exception& e) {
          what = e.what();
        } catch (...) {
        }
        p->log->error("{} {}: {}", req.method, req.path, what);
        send_json(res, 500, error_body("internal", what));
      });
  srv.set_logger([p](const httplib::Request& req, const httplib::Response& res) {
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_request_start).count();
    p->metrics.observe_request(t_route != nullptr ? t_route : "unmatched", req.method, res.status,
                               s);
    // Every submission and every refusal is an info line; a successful read
    // is a debug line (about 10 % of a read's cost at the rates a client can
    // reach; the reads are counted in pbd_gateway_requests_total).
    const bool read_ok = (req.method == "GET" || req.method == "HEAD") && res.status < 400;
    p->log->log(read_ok ? spdlog::level::debug : spdlog::level::info,
                "{} {} {} from {} ({} bytes in, {} out)", req.method, req.path, res.status,
                req.remote_addr, req.body.size(), res.body.size());
  });
}

HttpApi::~HttpApi() { stop(); }

void HttpApi::start() {
  const auto& s = impl_->settings;
  if (!impl_->server.bind_to_port(s.address, s.port)) {
    const int err = errno;
    throw common::StartupError(
        "cannot listen on " + s.address + ":" + std::to_string(s.port) + " (" +
        (err != 0 ? std::strerror(err) : "bind failed") +
        "); free the port or set gateway.listen_port / PBD_GATEWAY_LISTEN_PORT");
  }
  impl_->thread = std::thread([this] { impl_->server.listen_after_bind(); });
  impl_->log->info("HTTP API on http://{}:{}", s.address, s.port);
}

void HttpApi::stop() {
  if (!impl_->thread.joinable()) return;
  impl_->stopping = true;
  impl_->server.stop();
  impl_->thread.join();
}

}  // namespace pbd::gateway
