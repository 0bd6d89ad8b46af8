// pbdctl: command-line client of the pbd gateway.
//
//   pbdctl [--gateway URL] health [--json]
//
// Exit status: 0 all services up, 1 some service down or degraded,
// 2 the gateway could not be reached or answered an error, 3 bad command line.

#include <httplib.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

namespace {

constexpr int kAllUp = 0;
constexpr int kNotAllUp = 1;
constexpr int kNoGateway = 2;
constexpr int kUsage = 3;

int health(const std::string& gateway, bool json) {
  httplib::Client cli(gateway);
  cli.set_connection_timeout(3);
  cli.set_read_timeout(5);
  auto res = cli.Get("/v1/health");
  if (!res) {
    std::fprintf(stderr, "pbdctl: cannot reach the gateway at %s: %s\n", gateway.c_str(),
                 httplib::to_string(res.error()).c_str());
    return kNoGateway;
  }
  nlohmann::json body = nlohmann::json::parse(res->body, nullptr, false);
  if (res->status != 200 || body.is_discarded()) {
    std::fprintf(stderr, "pbdctl: gateway answered HTTP %d: %s\n", res->status, res->body.c_str());
    return kNoGateway;
  }
  if (json) {
    std::cout << body.dump(2) << "\n";
  } else {
    std::printf("%-12s %-10s %-9s %-9s %-8s %s\n", "SERVICE", "STATE", "HEARTBEAT", "UPTIME",
                "PID", "LAST ERROR");
    for (const auto& s : body.at("services")) {
      const auto age = s.at("heartbeat_age_s");
      const std::string age_s = age.is_null() ? "never" : std::to_string(age.get<double>()).substr(0, 5) + "s";
      const std::string up_s = s.contains("uptime_s")
                                   ? std::to_string(s.at("uptime_s").get<double>()).substr(0, 7) + "s"
                                   : "-";
      const std::string pid = s.contains("pid") ? std::to_string(s.at("pid").get<int>()) : "-";
      const std::string err = s.contains("last_error") ? s.at("last_error").get<std::string>() : "";
      std::printf("%-12s %-10s %-9s %-9s %-8s %s\n", s.at("name").get<std::string>().c_str(),
                  s.at("state").get<std::string>().c_str(), age_s.c_str(), up_s.c_str(),
                  pid.c_str(), err.c_str());
    }
    std::printf("overall: %s\n", body.at("status").get<std::string>().c_str());
  }
  return body.at("status") == "ok" ? kAllUp : kNotAllUp;
}

int run(int argc, char** argv) {
  CLI::App app("pbdctl: command-line client of the pbd gateway");
  std::string gateway = "http://127.0.0.1:8080";
  if (const char* env = std::getenv("PBD_GATEWAY_URL"); env != nullptr && *env != '\0') gateway = env;
  app.add_option("--gateway", gateway, "gateway base URL (default $PBD_GATEWAY_URL or http://127.0.0.1:8080)");
  app.require_subcommand(1);
  bool json = false;
  auto* h = app.add_subcommand("health", "show every service's state and heartbeat age");
  h->add_flag("--json", json, "print the gateway's JSON instead of a table");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kAllUp : kUsage;
  }
  try {
    if (h->parsed()) return health(gateway, json);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pbdctl: unexpected answer from the gateway: %s\n", e.what());
    return kNoGateway;
  }
  return kNoGateway;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pbdctl: %s\n", e.what());
    return kNoGateway;
  }
}
