// Eigen (through the model and bundle headers) comes in here, httplib does
// not: the HTTP calls are client.cpp's.
#include "commands.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>

#include "pbd/api/error.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/bundle/bundle.hpp"
#include "pbd/learning/tasks/abstraction.hpp"

namespace pbd::pbdctl {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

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

/// GETs `path` and prints it.
int show(const Options& o, const std::string& path, void (*print)(const json&)) {
  return print_doc(o, get_json(o, path), print);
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
  stream_events(
      o, "/v1/jobs/" + url_encode(id) + "/events",
      [&](const json& j) {
        last = j;
        if (!o.json) show_progress(j, tty);
        if (o.json) std::cout << j.dump() << "\n" << std::flush;
      },
      [&] {
        if (!o.json && tty) std::fprintf(stderr, "\n");
      });
  if (last.is_null())
    throw Failure{kNoGateway, "the event stream of job " + id + " ended without an event"};
  return last;
}

/// Removes a temporary file when it goes out of scope.
struct RemoveFile {
  explicit RemoveFile(std::optional<fs::path> path) : p(std::move(path)) {}
  std::optional<fs::path> p;
  RemoveFile(const RemoveFile&) = delete;
  RemoveFile& operator=(const RemoveFile&) = delete;
  RemoveFile(RemoveFile&&) = delete;
  RemoveFile& operator=(RemoveFile&&) = delete;
  ~RemoveFile() {
    std::error_code ec;
    if (p) fs::remove(*p, ec);
  }
};

/// The .tar to upload for `input`: itself, or the directory tarred into
/// `temp` with the bundle code's own writer (manifest.json on top).
fs::path bundle_tar(const fs::path& input, std::optional<fs::path>& temp) {
  if (!fs::exists(input)) throw Failure{kUsage, "no such file or directory: " + input.string()};
  if (!fs::is_directory(input)) return input;
  temp = fs::temp_directory_path() / ("pbdctl-" + std::to_string(getpid()) + ".tar");
  try {
    bundle::write_bundle_tar(input, *temp);
  } catch (const std::exception& e) {
    throw Failure{kUsage, std::string("cannot tar ") + input.string() + ": " + e.what()};
  }
  return *temp;
}

/// The object label an action's object id names, or "-".
std::string object_label(const json& model, const json& object_id) {
  if (!object_id.is_string()) return "-";
  for (const auto& obj : model.at("objects")) {
    if (obj.at("id") == object_id) return obj.value("label", object_id.get<std::string>());
  }
  return object_id.get<std::string>();
}

/// The hand actions of model `m` as Table I of the first paper lays them out.
void print_actions(const json& m) {
  std::printf("\n%3s %-15s %-16s %-6s %-14s %s\n", "#", "TIME [s]", "ACTION", "HAND", "OBJECT",
              "POSITION (table, m)");
  int n = 0;
  for (const auto& a : m.at("actions")) {
    const auto& t = a.at("time_stamp").at("value");
    const auto& p = a.at("position").at("value");
    const std::string time =
        fixed(t.at("start_s").get<double>(), 2) + "-" + fixed(t.at("stop_s").get<double>(), 2);
    // Appended piece by piece: GCC 12 sees a false -Wrestrict overlap in
    // `"(" + std::string&&` once this function is inlined.
    std::string pos = "(";
    for (int i = 0; i < 3; ++i) {
      pos += fixed(p.at(i).get<double>(), 3);
      pos += i < 2 ? ", " : ")";
    }
    std::printf("%3d %-15s %-16s %-6s %-14s %s\n", n++, time.c_str(),
                a.at("action_symbol").at("value").get<std::string>().c_str(),
                a.at("hand").at("value").get<std::string>().c_str(),
                object_label(m, a.at("object_model").at("value")).c_str(), pos.c_str());
  }
}

json read_json_file(const std::string& file, const std::string& what) {
  std::ifstream in(file);
  if (!in) throw Failure{kUsage, "cannot read " + what + " file " + file};
  const json j = json::parse(in, nullptr, false);
  if (j.is_discarded()) throw Failure{kUsage, what + " file " + file + " is not JSON"};
  return j;
}

/// The plan's shape is pbd-motion's (api/schemas/plan.schema.json): its
/// scalars, the binding of model objects to scene objects, the fallbacks
/// taken and the execution check; the trajectories only with --json.
void print_plan_body(const json& plan) {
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
  if (p.at("plan").is_object()) print_plan_body(p.at("plan"));
}

}  // namespace

int health(const Options& o) {
  const json body = get_health(o);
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

int jobs_show(const Options& o, const std::string& id) {
  return show(o, "/v1/jobs/" + url_encode(id), print_job);
}

int submit(const Options& o, const fs::path& input, double rate, bool rate_given, bool no_wait) {
  std::optional<fs::path> temp;
  const fs::path tar = bundle_tar(input, temp);
  const RemoveFile remove{temp};

  const bool tty = isatty(STDERR_FILENO) != 0;
  std::string path = "/v1/demonstrations";
  if (rate_given) path += "?rate=" + fixed(rate, 3);
  std::size_t last_percent = 101;
  const json job = post_tar(
      o, path, tar,
      [&](std::size_t sent, std::size_t size) {
        const std::size_t percent = size == 0 ? 100 : sent * 100 / size;
        if (!o.json && tty && percent != last_percent) {
          std::fprintf(stderr, "\r\033[Kuploading %s: %zu%%", tar.filename().c_str(), percent);
          last_percent = percent;
        }
      },
      [&] {
        if (!o.json && tty) std::fprintf(stderr, "\n");
      });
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
  print_actions(m);
  std::printf("\n%zu objects:", m.at("objects").size());
  for (const auto& obj : m.at("objects")) std::printf(" %s", obj.value("label", "?").c_str());
  std::printf("\n");
  // The abstract task, as Table I of the second paper states it, in the
  // words pbd-learning's job report uses (learning::describe).
  try {
    const auto model = api::task_model_from_json(m);
    std::printf("\nthe task:\n");
    for (const auto& line : learning::describe(model)) std::printf("  %s\n", line.c_str());
  } catch (const api::InputError& e) {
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
  if (!o.json) std::fprintf(stderr, "planning...\n");
  // Planning may take tens of seconds; the gateway waits gateway.plan_timeout_s.
  const json p = post_json(o, "/v1/tasks", body, 201, 600, "the gateway's plan");
  return print_doc(o, p, print_plan);
}

int plan_show(const Options& o, const std::string& id) {
  return show(o, "/v1/plans/" + url_encode(id), print_plan);
}

}  // namespace pbd::pbdctl
