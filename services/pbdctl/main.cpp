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
//
// This file is the command line; the commands are commands.cpp, the HTTP
// calls client.cpp (library pbd::service::pbdctl).

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "commands.hpp"

namespace {

using namespace pbd::pbdctl;

/// What the command line gave: the options and each command's arguments,
/// and the (sub)commands to tell which one was given.
struct CommandLine {
  Options o;

  CLI::App* health = nullptr;

  CLI::App* submit = nullptr;
  std::string bundle;
  double rate = 0;
  CLI::Option* rate_opt = nullptr;
  bool no_wait = false;

  CLI::App* jobs_show = nullptr;
  std::string job_id;

  CLI::App* models_list = nullptr;
  ListFilters filters;
  CLI::App* models_show = nullptr;
  CLI::App* models_versions = nullptr;
  std::string model_id;
  int version = 0;

  CLI::App* task_run = nullptr;
  std::string task_model, task_model_file, scene;
  int task_version = 0;

  CLI::App* plan_show = nullptr;
  std::string plan_id;
};

void add_global_options(CLI::App& app, CommandLine& c) {
  if (const char* env = std::getenv("PBD_GATEWAY_URL"); env != nullptr && *env != '\0')
    c.o.gateway = env;
  if (const char* env = std::getenv("PBD_TOKEN"); env != nullptr) c.o.token = env;
  app.add_option("--gateway", c.o.gateway,
                 "gateway base URL (default $PBD_GATEWAY_URL or http://127.0.0.1:8080)");
  app.add_option("--token", c.o.token, "bearer token (default $PBD_TOKEN)");
  app.add_flag("--json", c.o.json, "print the gateway's JSON instead of tables");
  app.require_subcommand(1);
}

void add_job_commands(CLI::App& app, CommandLine& c) {
  c.health = app.add_subcommand("health", "show every service's state and heartbeat age");

  auto* sub =
      app.add_subcommand("submit", "upload a demonstration bundle and follow the learning job");
  sub->add_option("bundle", c.bundle, "bundle directory or .tar")->required();
  c.rate_opt =
      sub->add_option("--rate", c.rate, "playback rate: 1 real time, 0 as fast as possible");
  sub->add_flag("--no-wait", c.no_wait, "print the job and return without following it");
  c.submit = sub;

  auto* jobs = app.add_subcommand("jobs", "learning jobs");
  jobs->require_subcommand(1);
  c.jobs_show = jobs->add_subcommand("show", "a job's status");
  c.jobs_show->add_option("id", c.job_id, "job id")->required();
}

void add_model_commands(CLI::App& app, CommandLine& c) {
  auto* models = app.add_subcommand("models", "stored task models");
  models->require_subcommand(1);
  auto* list = models->add_subcommand("list", "list models (latest versions)");
  ListFilters& f = c.filters;
  list->add_option("--action", f.action,
                   "an action symbol: power_grasp, precision_grasp, release, pour, hand_over");
  list->add_option("--object", f.object, "an object label an action manipulates");
  list->add_option("--hand", f.hand, "left, right or both");
  list->add_option("--created-after", f.created_after, "ISO 8601 time");
  list->add_option("--demonstration", f.demonstration, "a demonstration id");
  list->add_flag("--all-versions", f.all_versions, "every version, not only the latest");
  list->add_option("--limit", f.limit, "at most this many (1-1000)");
  list->add_option("--offset", f.offset, "skip this many");
  c.models_list = list;
  auto* show = models->add_subcommand("show", "one model, its hand actions as a table");
  show->add_option("id", c.model_id, "model id")->required();
  show->add_option("--version", c.version, "a version (default the latest)");
  c.models_show = show;
  c.models_versions = models->add_subcommand("versions", "every version of a model");
  c.models_versions->add_option("id", c.model_id, "model id")->required();
}

void add_task_commands(CLI::App& app, CommandLine& c) {
  auto* task = app.add_subcommand("task", "tasks");
  task->require_subcommand(1);
  auto* run = task->add_subcommand("run", "plan a model in a scene");
  auto* m_opt = run->add_option("--model", c.task_model, "a stored model's id");
  auto* mf_opt = run->add_option("--model-file", c.task_model_file,
                                 "a task model JSON file (from another machine)");
  m_opt->excludes(mf_opt);
  run->add_option("--version", c.task_version, "with --model: a version (default the latest)");
  run->add_option("--scene", c.scene, "a scene description JSON file, or current")->required();
  c.task_run = run;

  auto* plan = app.add_subcommand("plan", "plans");
  plan->require_subcommand(1);
  c.plan_show = plan->add_subcommand("show", "a plan");
  c.plan_show->add_option("id", c.plan_id, "plan id")->required();
}

/// Runs the command the command line gave; a Failure or an unreadable
/// answer is one line on stderr and its exit code.
int run_command(const CommandLine& c) {
  const Options& o = c.o;
  try {
    if (c.health->parsed()) return health(o);
    if (c.submit->parsed()) return submit(o, c.bundle, c.rate, c.rate_opt->count() > 0, c.no_wait);
    if (c.jobs_show->parsed()) return jobs_show(o, c.job_id);
    if (c.models_list->parsed()) return models_list(o, c.filters);
    if (c.models_show->parsed()) return models_show(o, c.model_id, c.version);
    if (c.models_versions->parsed()) return models_versions(o, c.model_id);
    if (c.task_run->parsed())
      return task_run(o, c.task_model, c.task_version, c.task_model_file, c.scene);
    if (c.plan_show->parsed()) return plan_show(o, c.plan_id);
  } catch (const Failure& e) {
    std::fprintf(stderr, "pbdctl: %s\n", e.message.c_str());
    return e.code;
  } catch (const nlohmann::json::exception& e) {
    std::fprintf(stderr, "pbdctl: unexpected answer from the gateway: %s\n", e.what());
    return kNoGateway;
  }
  return kUsage;
}

int run(int argc, char** argv) {
  CLI::App app("pbdctl: command-line client of the pbd gateway");
  CommandLine c;
  add_global_options(app, c);
  add_job_commands(app, c);
  add_model_commands(app, c);
  add_task_commands(app, c);
  try {
    app.parse(argc, argv);
    if (c.task_run->parsed() && c.task_model.empty() && c.task_model_file.empty()) {
      throw CLI::ValidationError("task run", "give --model ID or --model-file FILE");
    }
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kOk : kUsage;
  }
  return run_command(c);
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
