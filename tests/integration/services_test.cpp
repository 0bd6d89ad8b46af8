// Integration: the five real service processes on a private DDS domain
// (PBD_DDS_DOMAIN from CTest), the gateway on a free 127.0.0.1 port, read
// over HTTP; a service killed with SIGKILL is reported down, and ready again
// after a restart. The gateway's answers are checked against api/openapi.yaml.

#include <httplib.h>
#include <signal.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "openapi.hpp"
#include "process.hpp"
#include "test_env.hpp"

namespace pbd::test {
namespace {

using namespace std::chrono_literals;
constexpr auto kGuard = 30s;  // hang guard only

const std::vector<std::string> kServices = {"perception", "learning", "motion", "devices",
                                            "gateway"};

std::string binary(const std::string& service) {
  return std::string(PBD_BIN_DIR) + "/pbd-" + service;
}

struct CtlRun {
  int code;
  std::string out;
  std::string err;
};

/// Runs `pbdctl health` against the gateway on `port`.
CtlRun pbdctl_health(int port, const std::string& tag) {
  Process p("pbdctl-" + tag,
            {std::string(PBD_BIN_DIR) + "/pbdctl", "--gateway",
             "http://127.0.0.1:" + std::to_string(port), "health"},
            {}, log_dir());
  const auto code = p.wait(kGuard);
  return {code.value_or(-1), p.out(), p.err()};
}

class Cluster {
 public:
  Cluster() : port_(free_port()) {
    for (const auto& s : kServices) start(s);
  }
  void start(const std::string& s) {
    procs_.erase(s);
    procs_.emplace(
        s, std::make_unique<Process>(s, std::vector<std::string>{binary(s)}, env(), log_dir()));
  }
  Process& proc(const std::string& s) { return *procs_.at(s); }
  std::map<std::string, std::string> env() const {
    return {{"PBD_GATEWAY_LISTEN_PORT", std::to_string(port_)},
            {"PBD_LOG_FORMAT", "json"},
            {"PBD_LOG_LEVEL", "debug"}};
  }
  int port() const { return port_; }

  /// GET /v1/health; null json if the gateway does not answer (yet).
  nlohmann::json health() const {
    httplib::Client cli("127.0.0.1", port_);
    cli.set_connection_timeout(1);
    auto res = cli.Get("/v1/health");
    if (!res || res->status != 200) return nullptr;
    return nlohmann::json::parse(res->body);
  }
  static const nlohmann::json* service(const nlohmann::json& h, const std::string& name) {
    for (const auto& s : h.at("services")) {
      if (s.at("name") == name) return &s;
    }
    return nullptr;
  }

 private:
  int port_;
  std::map<std::string, std::unique_ptr<Process>> procs_;
};

class ServicesTest : public ::testing::Test {
 protected:
  OpenApi spec_{PBD_OPENAPI_SPEC};
};

TEST_F(ServicesTest, HealthShowsKilledServiceDownAndRestartedServiceReady) {
  Cluster c;
  nlohmann::json h;
  ASSERT_TRUE(eventually(
      [&] {
        h = c.health();
        return !h.is_null() && h.at("status") == "ok";
      },
      kGuard))
      << (h.is_null() ? "gateway never answered" : h.dump(2));
  EXPECT_EQ(spec_.validate(spec_.response_schema("/v1/health", "get", 200), h),
            std::vector<std::string>{});
  ASSERT_EQ(h.at("services").size(), kServices.size());
  for (const auto& s : kServices) {
    const auto* st = Cluster::service(h, s);
    ASSERT_NE(st, nullptr) << s;
    EXPECT_EQ(st->at("state"), "ready") << s;
    EXPECT_EQ(st->at("pid"), c.proc(s).pid()) << s;
  }
  const CtlRun ok = pbdctl_health(c.port(), "ok");
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_NE(ok.out.find("overall: ok"), std::string::npos) << ok.out;
  EXPECT_NE(ok.out.find("motion       ready"), std::string::npos) << ok.out;

  c.proc("motion").signal(SIGKILL);
  ASSERT_TRUE(eventually(
      [&] {
        h = c.health();
        return !h.is_null() && !Cluster::service(h, "motion")->at("up").get<bool>();
      },
      kGuard));
  EXPECT_EQ(Cluster::service(h, "motion")->at("state"), "down");
  EXPECT_EQ(Cluster::service(h, "motion")->at("reported_state"), "ready");
  EXPECT_EQ(h.at("status"), "down");
  EXPECT_TRUE(Cluster::service(h, "learning")->at("up").get<bool>()) << "others unaffected";
  EXPECT_EQ(spec_.validate(spec_.response_schema("/v1/health", "get", 200), h),
            std::vector<std::string>{});
  const CtlRun down = pbdctl_health(c.port(), "down");
  EXPECT_EQ(down.code, 1) << "pbdctl tells scripts that a service is down";
  EXPECT_NE(down.out.find("motion       down"), std::string::npos) << down.out;

  c.start("motion");
  ASSERT_TRUE(eventually(
      [&] {
        h = c.health();
        return !h.is_null() && h.at("status") == "ok";
      },
      kGuard))
      << h.dump(2);
  EXPECT_EQ(Cluster::service(h, "motion")->at("pid"), c.proc("motion").pid()) << "the new process";

  // Clean stop: SIGTERM drains and exits 0, and the gateway sees it go.
  c.proc("learning").signal(SIGTERM);
  EXPECT_EQ(c.proc("learning").wait(kGuard), 0) << c.proc("learning").err();
  ASSERT_TRUE(eventually(
      [&] {
        h = c.health();
        return !h.is_null() && !Cluster::service(h, "learning")->at("up").get<bool>();
      },
      kGuard));
  for (const auto& s : {"perception", "motion", "devices", "gateway"}) {
    c.proc(s).signal(SIGTERM);
    EXPECT_EQ(c.proc(s).wait(kGuard), 0) << s << ": " << c.proc(s).err();
  }

  // PBD_LOG_FORMAT=json: every log line is one JSON object, and the gateway
  // logged each request (a successful read at debug level).
  std::istringstream lines(c.proc("gateway").err());
  std::string line;
  int requests = 0;
  while (std::getline(lines, line)) {
    const auto j = nlohmann::json::parse(line, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << "not JSON: " << line;
    EXPECT_EQ(j.at("logger"), "pbd-gateway");
    if (j.at("msg").get<std::string>().rfind("GET /v1/health 200 from 127.0.0.1", 0) == 0) {
      ++requests;
      EXPECT_EQ(j.value("level", ""), "debug") << line;
    }
  }
  EXPECT_GT(requests, 3);
}

TEST_F(ServicesTest, GatewayErrorsAreJsonAsTheSpecSays) {
  const int port = free_port();
  Process gw(
      "gateway", {binary("gateway")},
      {{"PBD_GATEWAY_LISTEN_PORT", std::to_string(port)}, {"PBD_GATEWAY_BODY_LIMIT_BYTES", "1024"}},
      log_dir());
  httplib::Client cli("127.0.0.1", port);
  ASSERT_TRUE(eventually([&] { return static_cast<bool>(cli.Get("/v1/health")); }, kGuard))
      << gw.err();
  const auto error_schema = spec_.schema("Error");
  const auto expect_error = [&](const httplib::Result& res, int status, const std::string& code) {
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, status);
    EXPECT_EQ(res->get_header_value("Content-Type"), "application/json");
    const auto body = nlohmann::json::parse(res->body);
    EXPECT_EQ(spec_.validate(error_schema, body), std::vector<std::string>{}) << body.dump();
    EXPECT_EQ(body.at("error").at("code"), code);
  };
  expect_error(cli.Get("/v1/no-such-route"), 404, "not_found");
  expect_error(cli.Post("/v1/health", "{}", "application/json"), 405, "method_not_allowed");
  (void)spec_.response_schema("/v1/health", "get", 405);  // declared in the spec
  expect_error(cli.Post("/v1/health", std::string(4096, 'x'), "application/json"), 413,
               "payload_too_large");
  (void)spec_.response_schema("/v1/health", "get", 413);
  gw.signal(SIGTERM);
  EXPECT_EQ(gw.wait(kGuard), 0) << gw.err();
}

TEST(Pbdctl, UnreachableGatewayIsExitTwoWithOneLine) {
  const CtlRun r = pbdctl_health(free_port(), "unreachable");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("cannot reach the gateway"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

// A bad start must end in a non-zero exit with one clear line on stderr.
struct BadStart {
  std::string name;
  std::vector<std::string> args;
  std::map<std::string, std::string> env;
  int exit_code;
  std::vector<std::string> must_say;
};

class BadInputTest : public ::testing::TestWithParam<BadStart> {};

TEST_P(BadInputTest, ExitsNonZeroWithOneClearLine) {
  const BadStart& b = GetParam();
  const auto dir = log_dir();
  std::filesystem::create_directories(dir);
  std::vector<std::string> argv = {binary(b.name == "port_in_use" ? "gateway" : "learning")};
  for (auto a : b.args) {
    const auto at = a.find("@DIR@");
    if (at != std::string::npos) a.replace(at, 5, dir.string());
    argv.push_back(a);
  }
  auto write = [&](const std::string& file, const std::string& text) {
    std::ofstream(dir / file) << text;
  };
  write("malformed.yaml", "dds:\n  domain: [1,\n");
  write("unknown.yaml", "dds:\n  domian: 3\n");

  std::map<std::string, std::string> env = b.env;
  std::optional<ListeningSocket> blocker;  // holds the port for the port-in-use case
  if (b.name == "port_in_use")
    env["PBD_GATEWAY_LISTEN_PORT"] = std::to_string(blocker.emplace().port());
  Process p(b.name, argv, env, dir);
  const auto code = p.wait(kGuard);
  ASSERT_TRUE(code.has_value()) << "hung";
  EXPECT_EQ(*code, b.exit_code) << p.err();
  std::string err = p.err();
  while (!err.empty() && err.back() == '\n') err.pop_back();
  EXPECT_EQ(err.find('\n'), std::string::npos) << "one line only:\n" << err;
  for (const auto& word : b.must_say)
    EXPECT_NE(err.find(word), std::string::npos) << word << " in: " << err;
}

INSTANTIATE_TEST_SUITE_P(
    Services, BadInputTest,
    ::testing::Values(
        BadStart{
            "missing_config", {"--config", "@DIR@/nope.yaml"}, {}, 2, {"cannot open", "nope.yaml"}},
        BadStart{"malformed_config",
                 {"--config", "@DIR@/malformed.yaml"},
                 {},
                 2,
                 {"malformed YAML", "line"}},
        BadStart{"unknown_key",
                 {"--config", "@DIR@/unknown.yaml"},
                 {},
                 2,
                 {"dds.domian", "unknown key"}},
        BadStart{"domain_out_of_range", {}, {{"PBD_DDS_DOMAIN", "300"}}, 2, {"dds.domain", "300"}},
        BadStart{
            "domain_cannot_be_joined",
            {},
            {{"CYCLONEDDS_URI",
              "<CycloneDDS><Domain><General><Interfaces><NetworkInterface name=\"pbd-no-such-if\"/>"
              "</Interfaces></General></Domain></CycloneDDS>"}},
            3,
            {"cannot join DDS domain"}},
        BadStart{"port_in_use", {}, {}, 4, {"cannot listen on 127.0.0.1", "gateway.listen_port"}}),
    [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace pbd::test
