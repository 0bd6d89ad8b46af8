// pbdctl: command-line client of the pbd gateway (docs/gateway.md).
//
//   pbdctl [--gateway URL] [--token T] [--json] COMMAND
//     health
//     submit BUNDLE_DIR_OR_TAR [--rate R] [--no-wait]
//     jobs show ID
//     models list [--action A] [--object L] [--hand H] [--created-after T]
//                 [--demonstration D] [--all-versions] [--limit N] [--offset N]
//     models show ID [--version N]
//     models versions ID
//     task run (--model ID [--version N] | --model-file FILE) --scene FILE|current
//     plan show ID
//
// Tables for people; --json prints the gateway's JSON for scripts. The
// token comes from --token, else $PBD_TOKEN; the gateway from --gateway,
// else $PBD_GATEWAY_URL, else http://127.0.0.1:8080.
//
// Exit status: 0 done; 1 a service is down (health) or the job failed
// (submit); 2 the gateway could not be reached or answered 5xx; 3 bad
// command line or unreadable input file; 4 the gateway refused the token
// (401/403); 5 the gateway refused the request (other 4xx: bad input, not
// found).

// Eigen (through sim/bundle.hpp) before httplib: httplib pulls in
// <resolv.h>, whose `_res` macro breaks Eigen's parameter names.
#include "pbd/api/error.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/bundle/bundle.hpp"
#include "pbd/learning/tasks/abstraction.hpp"

#include <httplib.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kOk = 0;
constexpr int kNotOk = 1;
constexpr int kNoGateway = 2;
constexpr int kUsage = 3;
constexpr int kAuth = 4;
constexpr int kRefused = 5;

/// A failure with its exit code and one line for stderr.
struct Failure {
  int code;
  std::string message;
};

struct Options {
  std::string gateway = "http://127.0.0.1:8080";
  std::string token;
  bool json = false;
};

httplib::Headers headers(const Options& o) {
  httplib::Headers h;
  if (!o.token.empty()) h.emplace("Authorization", "Bearer " + o.token);
  return h;
}

std::unique_ptr<httplib::Client> client(const Options& o, int read_timeout_s = 30) {
  auto cli = std::make_unique<httplib::Client>(o.gateway);
  cli->set_connection_timeout(3);
  cli->set_read_timeout(read_timeout_s);
  cli->set_write_timeout(60);
  return cli;
}

/// Turns a failed or non-2xx answer into a Failure naming the error and field.
[[noreturn]] void fail_answer(const Options& o, const httplib::Result& res) {
  if (!res) {
    throw Failure{kNoGateway, "cannot reach the gateway at " + o.gateway + ": " +
                                  httplib::to_string(res.error())};
  }
  const json body = json::parse(res->body, nullptr, false);
  std::string what = res->body.substr(0, 200);
  if (!body.is_discarded() && body.contains("error")) {
    const auto& e = body.at("error");
    what = e.value("code", "") + ": " + e.value("message", "");
    if (e.contains("field") && e.at("field").is_string())
      what += " (field " + e.at("field").get<std::string>() + ")";
  }
  const int code = res->status == 401 || res->status == 403 ? kAuth
                   : res->status >= 500                     ? kNoGateway
                                                            : kRefused;
  std::string hint;
  if (res->status == 401 && o.token.empty()) hint = "; give a token with --token or $PBD_TOKEN";
  throw Failure{code, "gateway answered HTTP " + std::to_string(res->status) + " " + what + hint};
}

json get_json(const Options& o, const std::string& path) {
  auto cli = client(o);
  auto res = cli->Get(path, headers(o));
  if (!res || res->status != 200) fail_answer(o, res);
  json body = json::parse(res->body, nullptr, false);
  if (body.is_discarded())
    throw Failure{kNoGateway, "the gateway's answer to " + path + " is not JSON"};
  return body;
}

std::string url_encode(const std::string& s) {
  std::string out;
  for (const unsigned char c : s) {
    if (std::isalnum(c) != 0 || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", c);
      out += buf;
    }
  }
  return out;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// ---- health ----------------------------------------------------------------

int health(const Options& o) {
  auto cli = client(o, 5);
  auto res = cli->Get("/v1/health");
  if (!res || res->status != 200) fail_answer(o, res);
  const json body = json::parse(res->body, nullptr, false);
  if (body.is_discarded()) throw Failure{kNoGateway, "the gateway's health is not JSON"};
  if (o.json) {
    std::cout << body.dump(2) << "\n";
  } else {
    std::printf("%-12s %-10s %-9s %-9s %-8s %s\n", "SERVICE", "STATE", "HEARTBEAT", "UPTIME", "PID",
                "LAST ERROR");
    for (const auto& s : body.at("services")) {
      const auto age = s.at("heartbeat_age_s");
      const std::string age_s =
          age.is_null() ? "never" : std::to_string(age.get<double>()).substr(0, 5) + "s";
      const std::string up_s =
          s.contains("uptime_s") ? std::to_string(s.at("uptime_s").get<double>()).substr(0, 7) + "s"
                                 : "-";
      const std::string pid = s.contains("pid") ? std::to_string(s.at("pid").get<int>()) : "-";
      const std::string err = s.contains("last_error") ? s.at("last_error").get<std::string>() : "";
      std::printf("%-12s %-10s %-9s %-9s %-8s %s\n", s.at("name").get<std::string>().c_str(),
                  s.at("state").get<std::string>().c_str(), age_s.c_str(), up_s.c_str(),
                  pid.c_str(), err.c_str());
    }
    std::printf("overall: %s\n", body.at("status").get<std::string>().c_str());
  }
  return body.at("status") == "ok" ? kOk : kNotOk;
}

// ---- jobs ------------------------------------------------------------------

/// Shown while a job's pbd-learning is gone (the Job's learning_alive false).
constexpr const char* kLearningGone =
    "not running: the job waits for a restarted pbd-learning to resume it";

void print_job(const json& j) {
  std::printf("job       %s\n", j.at("id").get<std::string>().c_str());
  std::printf("state     %s (%s%%)\n", j.at("state").get<std::string>().c_str(),
              fixed(100.0 * j.at("progress").get<double>(), 0).c_str());
  std::printf("stage     %s\n", j.at("stage").get<std::string>().c_str());
  if (!j.value("learning_alive", true)) std::printf("learning  %s\n", kLearningGone);
  if (!j.at("message").get<std::string>().empty())
    std::printf("message   %s\n", j.at("message").get<std::string>().c_str());
  if (j.at("model").is_object()) {
    std::printf("model     %s version %d\n", j.at("model").at("id").get<std::string>().c_str(),
                j.at("model").at("version").get<int>());
  }
  std::printf("updated   %s\n", j.at("updated_at").get<std::string>().c_str());
  std::printf("report    %s\n", j.at("links").at("report").get<std::string>().c_str());
}

/// Prints `j` with `print`, or as JSON with --json.
int print_doc(const Options& o, const json& j, void (*print)(const json&)) {
  if (o.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    print(j);
  }
  return kOk;
}

/// GETs `path` and prints it.
int show(const Options& o, const std::string& path, void (*print)(const json&)) {
  return print_doc(o, get_json(o, path), print);
}

int jobs_show(const Options& o, const std::string& id) {
  return show(o, "/v1/jobs/" + url_encode(id), print_job);
}

/// One progress line: a bar when stderr is a terminal (redrawn in place),
/// else one line per change.
void show_progress(const json& j, bool tty) {
  const double p = std::clamp(j.value("progress", 0.0), 0.0, 1.0);
  const int width = 30;
  const int filled = static_cast<int>(std::lround(p * width));
  const std::string bar = std::string(static_cast<std::size_t>(filled), '#') +
                          std::string(static_cast<std::size_t>(width - filled), '-');
  const std::string line =
      "[" + bar + "] " + fixed(100 * p, 0) + "% " + j.value("state", "") + ": " +
      j.value("stage", "") +
      (j.value("learning_alive", true) ? "" : std::string(" (pbd-learning ") + kLearningGone + ")");
  if (tty) {
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
}

/// Follows GET /v1/jobs/{id}/events until the job ends; returns its last status.
json follow_job(const Options& o, const std::string& id) {
  const bool tty = isatty(STDERR_FILENO) != 0;
  json last;
  std::string buffer;
  auto cli = client(o, 60);  // the gateway sends a comment every 15 s
  httplib::Headers h = headers(o);
  h.emplace("Accept", "text/event-stream");
  int status = 0;
  auto res = cli->Get(
      "/v1/jobs/" + url_encode(id) + "/events", h,
      [&](const httplib::Response& r) {
        status = r.status;
        return true;
      },
      [&](const char* data, std::size_t len) {
        if (status != 200) {
          buffer.append(data, len);
          return true;
        }
        buffer.append(data, len);
        for (auto end = buffer.find("\n\n"); end != std::string::npos; end = buffer.find("\n\n")) {
          const std::string event = buffer.substr(0, end);
          buffer.erase(0, end + 2);
          std::istringstream lines(event);
          std::string line;
          std::string payload;
          while (std::getline(lines, line)) {
            if (line.rfind("data: ", 0) == 0) payload += line.substr(6);
          }
          if (payload.empty()) continue;  // a keep-alive comment
          const json j = json::parse(payload, nullptr, false);
          if (j.is_discarded()) continue;
          last = j;
          if (!o.json) show_progress(j, tty);
          if (o.json) std::cout << j.dump() << "\n" << std::flush;
        }
        return true;
      });
  if (!o.json && tty) std::fprintf(stderr, "\n");
  if (!res) fail_answer(o, res);
  if (status != 200) {
    res->body = buffer;
    fail_answer(o, res);
  }
  if (last.is_null())
    throw Failure{kNoGateway, "the event stream of job " + id + " ended without an event"};
  return last;
}

int submit(const Options& o, const fs::path& input, double rate, bool rate_given, bool no_wait) {
  if (!fs::exists(input)) throw Failure{kUsage, "no such file or directory: " + input.string()};
  fs::path tar = input;
  std::optional<fs::path> temp;
  if (fs::is_directory(input)) {
    // Tar the directory with the bundle code's own writer (manifest.json on top).
    temp = fs::temp_directory_path() / ("pbdctl-" + std::to_string(getpid()) + ".tar");
    try {
      pbd::bundle::write_bundle_tar(input, *temp);
    } catch (const std::exception& e) {
      throw Failure{kUsage, std::string("cannot tar ") + input.string() + ": " + e.what()};
    }
    tar = *temp;
  }
  struct Remove {
    std::optional<fs::path> p;
    ~Remove() {
      std::error_code ec;
      if (p) fs::remove(*p, ec);
    }
  } remove{temp};

  const auto size = fs::file_size(tar);
  auto file = std::make_shared<std::ifstream>(tar, std::ios::binary);
  if (!*file) throw Failure{kUsage, "cannot read " + tar.string()};
  const bool tty = isatty(STDERR_FILENO) != 0;
  auto cli = client(o, 120);  // unpacking and validating a large bundle takes a while
  std::string path = "/v1/demonstrations";
  if (rate_given) path += "?rate=" + fixed(rate, 3);
  std::size_t last_percent = 101;
  auto res = cli->Post(
      path, headers(o), static_cast<std::size_t>(size),
      [&](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
        std::vector<char> buf(std::min<std::size_t>(length, 1 << 16));
        file->seekg(static_cast<std::streamoff>(offset));
        file->read(buf.data(), static_cast<std::streamsize>(buf.size()));
        const auto n = static_cast<std::size_t>(file->gcount());
        if (n == 0) return false;
        sink.write(buf.data(), n);
        const std::size_t percent = size == 0 ? 100 : (offset + n) * 100 / size;
        if (!o.json && tty && percent != last_percent) {
          std::fprintf(stderr, "\r\033[Kuploading %s: %zu%%", tar.filename().c_str(), percent);
          last_percent = percent;
        }
        return true;
      },
      "application/x-tar");
  if (!o.json && tty) std::fprintf(stderr, "\n");
  if (!res || res->status != 202) fail_answer(o, res);
  const json job = json::parse(res->body, nullptr, false);
  if (job.is_discarded())
    throw Failure{kNoGateway, "the gateway's answer to the upload is not JSON"};
  const std::string id = job.at("id").get<std::string>();
  if (no_wait) {
    if (o.json) {
      std::cout << job.dump(2) << "\n";
    } else {
      std::printf("job %s %s\n", id.c_str(), job.at("state").get<std::string>().c_str());
    }
    return kOk;
  }
  if (!o.json) std::fprintf(stderr, "job %s accepted; following its progress\n", id.c_str());
  const json last = follow_job(o, id);
  if (!o.json) print_job(last);
  return last.value("state", "") == "succeeded" ? kOk : kNotOk;
}

// ---- models ----------------------------------------------------------------

struct ListFilters {
  std::string action, object, hand, created_after, demonstration;
  bool all_versions = false;
  int limit = 0;
  int offset = -1;
};

int models_list(const Options& o, const ListFilters& f) {
  std::string q;
  const auto add = [&](const std::string& k, const std::string& v) {
    if (v.empty()) return;
    q += (q.empty() ? "?" : "&") + k + "=" + url_encode(v);
  };
  add("action", f.action);
  add("object", f.object);
  add("hand", f.hand);
  add("created_after", f.created_after);
  add("demonstration", f.demonstration);
  if (f.all_versions) add("all_versions", "true");
  if (f.limit > 0) add("limit", std::to_string(f.limit));
  if (f.offset >= 0) add("offset", std::to_string(f.offset));
  const json list = get_json(o, "/v1/models" + q);
  if (o.json) {
    std::cout << list.dump(2) << "\n";
    return kOk;
  }
  std::printf("%-24s %7s %-24s %-20s %7s %s\n", "ID", "VERSION", "NAME", "DEMONSTRATION", "ACTIONS",
              "CREATED");
  for (const auto& m : list.at("models")) {
    std::printf("%-24s %7d %-24s %-20s %7d %s\n", m.at("id").get<std::string>().c_str(),
                m.at("version").get<int>(), m.at("name").get<std::string>().c_str(),
                m.at("demonstration_id").get<std::string>().c_str(), m.at("actions").get<int>(),
                m.at("created_at").get<std::string>().c_str());
  }
  std::printf("%zu models\n", list.at("models").size());
  return kOk;
}

/// The object label an action's object id names, or "-".
std::string object_label(const json& model, const json& object_id) {
  if (!object_id.is_string()) return "-";
  for (const auto& obj : model.at("objects")) {
    if (obj.at("id") == object_id) return obj.value("label", object_id.get<std::string>());
  }
  return object_id.get<std::string>();
}

int models_show(const Options& o, const std::string& id, int version) {
  std::string path = "/v1/models/" + url_encode(id);
  if (version > 0) path += "?version=" + std::to_string(version);
  const json m = get_json(o, path);
  if (o.json) {
    std::cout << m.dump(2) << "\n";
    return kOk;
  }
  std::printf("model     %s version %d\n", m.at("id").get<std::string>().c_str(),
              m.at("version").get<int>());
  std::printf("name      %s\n", m.at("name").get<std::string>().c_str());
  std::printf("from      %s\n", m.at("provenance").value("demonstration_id", "").c_str());
  // The hand actions as Table I of the first paper lays them out.
  std::printf("\n%3s %-15s %-16s %-6s %-14s %s\n", "#", "TIME [s]", "ACTION", "HAND", "OBJECT",
              "POSITION (table, m)");
  int n = 0;
  for (const auto& a : m.at("actions")) {
    const auto& t = a.at("time_stamp").at("value");
    const auto& p = a.at("position").at("value");
    const std::string time =
        fixed(t.at("start_s").get<double>(), 2) + "-" + fixed(t.at("stop_s").get<double>(), 2);
    const std::string pos = "(" + fixed(p.at(0).get<double>(), 3) + ", " +
                            fixed(p.at(1).get<double>(), 3) + ", " +
                            fixed(p.at(2).get<double>(), 3) + ")";
    std::printf("%3d %-15s %-16s %-6s %-14s %s\n", n++, time.c_str(),
                a.at("action_symbol").at("value").get<std::string>().c_str(),
                a.at("hand").at("value").get<std::string>().c_str(),
                object_label(m, a.at("object_model").at("value")).c_str(), pos.c_str());
  }
  std::printf("\n%zu objects:", m.at("objects").size());
  for (const auto& obj : m.at("objects")) std::printf(" %s", obj.value("label", "?").c_str());
  std::printf("\n");
  // The abstract task, as Table I of the second paper states it, in the
  // words pbd-learning's job report uses (learning::describe).
  try {
    const auto model = pbd::api::task_model_from_json(m);
    std::printf("\nthe task:\n");
    for (const auto& line : pbd::learning::describe(model)) std::printf("  %s\n", line.c_str());
  } catch (const pbd::api::InputError& e) {
    std::fprintf(stderr, "pbdctl: the model does not read back as a task model: %s\n", e.what());
    return kNotOk;
  }
  return kOk;
}

int models_versions(const Options& o, const std::string& id) {
  const json v = get_json(o, "/v1/models/" + url_encode(id) + "/versions");
  if (o.json) {
    std::cout << v.dump(2) << "\n";
    return kOk;
  }
  std::printf("%7s %-24s %7s %s\n", "VERSION", "NAME", "ACTIONS", "CREATED");
  for (const auto& m : v.at("versions")) {
    std::printf("%7d %-24s %7d %s\n", m.at("version").get<int>(),
                m.at("name").get<std::string>().c_str(), m.at("actions").get<int>(),
                m.at("created_at").get<std::string>().c_str());
  }
  return kOk;
}

// ---- tasks and plans -------------------------------------------------------

json read_json_file(const std::string& file, const std::string& what) {
  std::ifstream in(file);
  if (!in) throw Failure{kUsage, "cannot read " + what + " file " + file};
  const json j = json::parse(in, nullptr, false);
  if (j.is_discarded()) throw Failure{kUsage, what + " file " + file + " is not JSON"};
  return j;
}

void print_plan(const json& p) {
  std::printf("plan      %s\n", p.at("id").get<std::string>().c_str());
  std::printf("state     %s\n", p.at("state").get<std::string>().c_str());
  if (p.at("error").is_object()) {
    const auto& e = p.at("error");
    std::printf("error     %s: %s%s\n", e.value("code", "").c_str(), e.value("message", "").c_str(),
                e.at("field").is_string()
                    ? (" (field " + e.at("field").get<std::string>() + ")").c_str()
                    : "");
  }
  if (p.at("plan").is_object()) {
    const auto& plan = p.at("plan");
    // The plan's shape is pbd-motion's (api/schemas/plan.schema.json): its
    // scalars, the binding of model objects to scene objects, the fallbacks
    // taken and the execution check; the trajectories only with --json.
    for (const auto& [k, v] : plan.items()) {
      if (v.is_primitive())
        std::printf("%-16s %s\n", k.c_str(),
                    v.is_string() ? v.get<std::string>().c_str() : v.dump().c_str());
    }
    if (plan.contains("binding") && plan.at("binding").is_array()) {
      std::printf("binding:\n");
      for (const auto& b : plan.at("binding")) {
        std::printf("  %s (%s) -> %s\n", b.value("model_object", "?").c_str(),
                    b.value("label", "?").c_str(), b.value("scene_object", "?").c_str());
      }
    }
    if (plan.contains("fallbacks") && plan.at("fallbacks").is_array()) {
      std::printf("fallbacks taken: %zu\n", plan.at("fallbacks").size());
      for (const auto& f : plan.at("fallbacks"))
        std::printf("  - %s\n", f.is_string() ? f.get<std::string>().c_str() : f.dump().c_str());
    }
    if (plan.contains("execution") && plan.at("execution").is_object()) {
      std::printf("execution: goal %s\n",
                  plan.at("execution").value("goal_reached", false) ? "reached" : "NOT reached");
    }
  }
}

int task_run(const Options& o, const std::string& model_id, int version,
             const std::string& model_file, const std::string& scene) {
  json body;
  if (!model_id.empty()) {
    body["model_id"] = model_id;
    if (version > 0) body["version"] = version;
  } else {
    body["model"] = read_json_file(model_file, "model");
  }
  body["scene"] = scene == "current" ? json("current") : read_json_file(scene, "scene");
  // Planning may take tens of seconds; the gateway waits gateway.plan_timeout_s.
  auto cli = client(o, 600);
  if (!o.json) std::fprintf(stderr, "planning...\n");
  auto res = cli->Post("/v1/tasks", headers(o), body.dump(), "application/json");
  if (!res || res->status != 201) fail_answer(o, res);
  const json p = json::parse(res->body, nullptr, false);
  if (p.is_discarded()) throw Failure{kNoGateway, "the gateway's plan is not JSON"};
  return print_doc(o, p, print_plan);
}

int plan_show(const Options& o, const std::string& id) {
  return show(o, "/v1/plans/" + url_encode(id), print_plan);
}

int run(int argc, char** argv) {
  CLI::App app("pbdctl: command-line client of the pbd gateway");
  Options o;
  if (const char* env = std::getenv("PBD_GATEWAY_URL"); env != nullptr && *env != '\0')
    o.gateway = env;
  if (const char* env = std::getenv("PBD_TOKEN"); env != nullptr) o.token = env;
  app.add_option("--gateway", o.gateway,
                 "gateway base URL (default $PBD_GATEWAY_URL or http://127.0.0.1:8080)");
  app.add_option("--token", o.token, "bearer token (default $PBD_TOKEN)");
  app.add_flag("--json", o.json, "print the gateway's JSON instead of tables");
  app.require_subcommand(1);

  auto* h = app.add_subcommand("health", "show every service's state and heartbeat age");

  auto* sub =
      app.add_subcommand("submit", "upload a demonstration bundle and follow the learning job");
  std::string bundle;
  double rate = 0;
  bool no_wait = false;
  sub->add_option("bundle", bundle, "bundle directory or .tar")->required();
  auto* rate_opt =
      sub->add_option("--rate", rate, "playback rate: 1 real time, 0 as fast as possible");
  sub->add_flag("--no-wait", no_wait, "print the job and return without following it");

  auto* jobs = app.add_subcommand("jobs", "learning jobs");
  jobs->require_subcommand(1);
  auto* jobs_show_cmd = jobs->add_subcommand("show", "a job's status");
  std::string job_id;
  jobs_show_cmd->add_option("id", job_id, "job id")->required();

  auto* models = app.add_subcommand("models", "stored task models");
  models->require_subcommand(1);
  auto* list = models->add_subcommand("list", "list models (latest versions)");
  ListFilters f;
  list->add_option("--action", f.action,
                   "an action symbol: power_grasp, precision_grasp, release, pour, hand_over");
  list->add_option("--object", f.object, "an object label an action manipulates");
  list->add_option("--hand", f.hand, "left, right or both");
  list->add_option("--created-after", f.created_after, "ISO 8601 time");
  list->add_option("--demonstration", f.demonstration, "a demonstration id");
  list->add_flag("--all-versions", f.all_versions, "every version, not only the latest");
  list->add_option("--limit", f.limit, "at most this many (1-1000)");
  list->add_option("--offset", f.offset, "skip this many");
  auto* show = models->add_subcommand("show", "one model, its hand actions as a table");
  std::string model_id;
  int version = 0;
  show->add_option("id", model_id, "model id")->required();
  show->add_option("--version", version, "a version (default the latest)");
  auto* versions = models->add_subcommand("versions", "every version of a model");
  versions->add_option("id", model_id, "model id")->required();

  auto* task = app.add_subcommand("task", "tasks");
  task->require_subcommand(1);
  auto* task_run_cmd = task->add_subcommand("run", "plan a model in a scene");
  std::string task_model, task_model_file, scene;
  int task_version = 0;
  auto* m_opt = task_run_cmd->add_option("--model", task_model, "a stored model's id");
  auto* mf_opt = task_run_cmd->add_option("--model-file", task_model_file,
                                          "a task model JSON file (from another machine)");
  m_opt->excludes(mf_opt);
  task_run_cmd->add_option("--version", task_version,
                           "with --model: a version (default the latest)");
  task_run_cmd->add_option("--scene", scene, "a scene description JSON file, or current")
      ->required();

  auto* plan = app.add_subcommand("plan", "plans");
  plan->require_subcommand(1);
  auto* plan_show_cmd = plan->add_subcommand("show", "a plan");
  std::string plan_id;
  plan_show_cmd->add_option("id", plan_id, "plan id")->required();

  try {
    app.parse(argc, argv);
    if (task_run_cmd->parsed() && task_model.empty() && task_model_file.empty()) {
      throw CLI::ValidationError("task run", "give --model ID or --model-file FILE");
    }
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kOk : kUsage;
  }
  try {
    if (h->parsed()) return health(o);
    if (sub->parsed()) return submit(o, bundle, rate, rate_opt->count() > 0, no_wait);
    if (jobs_show_cmd->parsed()) return jobs_show(o, job_id);
    if (list->parsed()) return models_list(o, f);
    if (show->parsed()) return models_show(o, model_id, version);
    if (versions->parsed()) return models_versions(o, model_id);
    if (task_run_cmd->parsed())
      return task_run(o, task_model, task_version, task_model_file, scene);
    if (plan_show_cmd->parsed()) return plan_show(o, plan_id);
  } catch (const Failure& e) {
    std::fprintf(stderr, "pbdctl: %s\n", e.message.c_str());
    return e.code;
  } catch (const json::exception& e) {
    std::fprintf(stderr, "pbdctl: unexpected answer from the gateway: %s\n", e.what());
    return kNoGateway;
  }
  return kUsage;
}

}  // namespace

int main(int argc, char** argv) {
  // A gateway that closes the connection mid-upload (413) is an answer to
  // read, not a reason to die of SIGPIPE.
  std::signal(SIGPIPE, SIG_IGN);
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pbdctl: %s\n", e.what());
    return kNoGateway;
  }
}
