#pragma once

// Integration: the real pbd-gateway process, on the test's own DDS domain and
// a free 127.0.0.1 port, read and written over HTTP; every JSON answer is
// checked against api/openapi.yaml (and task models and scenes against
// their api/schemas/ files).
//
// The gateway is tested alone: THIS TEST PROCESS STANDS IN FOR THE DDS SIDE
// OF pbd-learning, pbd-motion and pbd-perception. It publishes JobStatus,
// SceneState and PlanState and answers pbd/learning/start_job and
// pbd/motion/plan_task as a real DDS peer on the same topics those services
// use. It does not stand in for anything on the HTTP side: every request
// goes to the real gateway over TCP. The model store is a real SQLite file
// (or PostgreSQL database, gateway_models_test.cpp) the test fills through
// learning's store.
//
// This header is the shared part of the gateway's integration tests (one
// binary per resource: gateway_server_test.cpp, gateway_models_test.cpp,
// gateway_jobs_test.cpp, gateway_demonstrations_test.cpp,
// gateway_plans_test.cpp, gateway_pbdctl_test.cpp): the gateway process
// fixture, the stand-ins for the other services' DDS side, and helpers.
// Header-only: PBD_BIN_DIR, PBD_OPENAPI_SPEC, PBD_SCHEMA_DIR and
// PBD_TEST_LOG_DIR are defined per test binary.

// Eigen (sim/bundle.hpp) before httplib: <resolv.h>'s `_res` macro breaks Eigen.
#include "pbd/bundle/bundle.hpp"
#include "pbd/sim/demonstration/demonstration.hpp"

#include <arpa/inet.h>
#include <httplib.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <csignal>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <regex>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "json_schema.hpp"
#include "openapi.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/common/config.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"
#include "pbd/store/model_store.hpp"
#include "process.hpp"
#include "sample_models.hpp"
#include "service_peer.hpp"
#include "test_env.hpp"

namespace pbd::test {

namespace fs = std::filesystem;
namespace dds = pbd::common::dds;
using namespace std::chrono_literals;
using nlohmann::json;

inline constexpr auto kGuard = 30s;  // hang guard only

// Tokens of the test's token file.
inline const std::string kReadToken = "read-token-0123456789abcdef";
inline const std::string kSubmitToken = "submit-token-0123456789abcdef";
inline const std::string kBothToken = "both-token-0123456789abcdef";

inline std::uint32_t test_domain() {
  return static_cast<std::uint32_t>(
      common::Config::load(std::nullopt, common::process_env()).get_int("dds.domain"));
}

inline fs::path temp_dir() {
  std::string tmpl = (fs::temp_directory_path() / "pbd-gateway-test-XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp");
  return tmpl;
}

inline std::string file_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Entries of a directory (an empty jobs dir is "nothing stored").
inline std::vector<std::string> entries(const fs::path& dir) {
  std::vector<std::string> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  return out;
}

/// An HTTP exchange over a plain socket, for what httplib's client cannot
/// do: send headers (and part of a body) and read the answer that comes
/// before the rest of the body. Returns the status, the raw head and the body.
struct RawAnswer {
  int status = 0;
  std::string head;
  std::string body;
};
inline RawAnswer raw_http(int port, const std::string& request) {
  RawAnswer a;
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  timeval tv{10, 0};  // hang guard
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return a;
  }
  (void)send(fd, request.data(), request.size(), MSG_NOSIGNAL);
  std::string data;
  char buf[4096];
  for (;;) {
    const auto head_end = data.find("\r\n\r\n");
    if (head_end != std::string::npos) {
      a.head = data.substr(0, head_end);
      std::smatch m;
      static const std::regex kLength("Content-Length: ([0-9]+)", std::regex::icase);
      const std::size_t length = std::regex_search(a.head, m, kLength) ? std::stoul(m[1].str()) : 0;
      if (data.size() >= head_end + 4 + length) {
        a.body = data.substr(head_end + 4, length);
        break;
      }
    }
    const auto n = recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    data.append(buf, static_cast<std::size_t>(n));
  }
  close(fd);
  if (a.head.size() > 12) a.status = std::stoi(a.head.substr(9, 3));
  return a;
}

using StartJobPeer =
    ServicePeer<pbd_msgs_srv_dds__StartJob_Request_, pbd_msgs_srv_dds__StartJob_Response_>;
using PlanTaskPeer =
    ServicePeer<pbd_msgs_srv_dds__PlanTask_Request_, pbd_msgs_srv_dds__PlanTask_Response_>;

/// Writers of the state topics learning, perception and motion publish.
class StatePublisher {
 public:
  explicit StatePublisher(const dds::Participant& p)
      : job_topic_(p, common::kJobTopic),
        job_writer_(p, job_topic_, dds::Qos::state()),
        scene_topic_(p, common::kSceneTopic),
        scene_writer_(p, scene_topic_, dds::Qos::state()),
        plan_topic_(p, common::kPlanTopic),
        plan_writer_(p, plan_topic_, dds::Qos::state()) {}

  void job(const std::string& id, const std::string& state, double progress,
           const std::string& stage, const std::string& model_id = "", int version = 0,
           const std::string& message = "") {
    const std::string detail = json{{"gestures", 4}}.dump();
    pbd_msgs_msg_dds__JobStatus_ m{};
    m.job_id = const_cast<char*>(id.c_str());
    m.state = const_cast<char*>(state.c_str());
    m.progress = progress;
    m.stage = const_cast<char*>(stage.c_str());
    m.message = const_cast<char*>(message.c_str());
    m.model_id = const_cast<char*>(model_id.c_str());
    m.model_version = version;
    m.detail_json = const_cast<char*>(detail.c_str());
    m.stamp = common::now_stamp();
    job_writer_.write(m);
  }
  void scene(const json& scene, std::uint64_t revision) {
    const std::string text = scene.dump();
    pbd_msgs_msg_dds__SceneState_ m{};
    m.scene_json = const_cast<char*>(text.c_str());
    m.revision = revision;
    scene_writer_.write(m);
  }
  void plan(const std::string& id, const json& plan) {
    const std::string text = plan.dump();
    pbd_msgs_msg_dds__PlanState_ m{};
    m.plan_id = const_cast<char*>(id.c_str());
    m.plan_json = const_cast<char*>(text.c_str());
    plan_writer_.write(m);
  }

 private:
  dds::Topic<pbd_msgs_msg_dds__JobStatus_> job_topic_;
  dds::Writer<pbd_msgs_msg_dds__JobStatus_> job_writer_;
  dds::Topic<pbd_msgs_msg_dds__SceneState_> scene_topic_;
  dds::Writer<pbd_msgs_msg_dds__SceneState_> scene_writer_;
  dds::Topic<pbd_msgs_msg_dds__PlanState_> plan_topic_;
  dds::Writer<pbd_msgs_msg_dds__PlanState_> plan_writer_;
};

/// A small rendered demonstration bundle (directory and .tar), made once.
struct TestBundle {
  fs::path dir;
  fs::path tar;
};
inline const TestBundle& test_bundle() {
  static const TestBundle b = [] {
    const fs::path root = temp_dir();
    sim::DemonstrationRenderOptions opt;
    opt.fps = 1;
    opt.width = 96;
    opt.height = 64;
    TestBundle t{root / "pour", root / "pour.tar"};
    (void)sim::write_demonstration_bundle(t.dir, sim::simulate_demonstration("pour", 7),
                                          "gateway test pour", "pour", opt);
    bundle::write_bundle_tar(t.dir, t.tar);
    return t;
  }();
  return b;
}

class GatewayTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // The gateway may close a connection while this client still sends (413).
    std::signal(SIGPIPE, SIG_IGN);
    dir_ = temp_dir();
    jobs_dir_ = dir_ / "jobs";
    fs::create_directories(jobs_dir_);
    std::ofstream(dir_ / "tokens") << "# test tokens\n"
                                   << kReadToken << " read\n"
                                   << kSubmitToken << " submit   # upload only\n\n"
                                   << kBothToken << " read,submit\n";
    store_url_ = make_store();
    {
      auto store = store::open_store(store_url_);
      // sample_model(n): hand right for even n, left for odd; a pour in n % 5 == 0.
      for (int n = 0; n < 8; ++n) ASSERT_TRUE(store->put(sample_model(n)));
      ASSERT_TRUE(store->put(sample_model(3)));  // model-3 version 2
    }
    start_gateway();
  }
  /// The store the gateway serves, as a store URL: a fresh SQLite file.
  virtual std::string make_store() { return "sqlite:" + (dir_ / "models.db").string(); }
  void TearDown() override {
    if (gw_) stop_gateway();
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  void start_gateway(const std::map<std::string, std::string>& extra = {}) {
    port_ = free_port();
    std::map<std::string, std::string> env = {
        {"PBD_GATEWAY_LISTEN_PORT", std::to_string(port_)},
        {"PBD_GATEWAY_TOKEN_FILE", (dir_ / "tokens").string()},
        {"PBD_JOBS_DIR", jobs_dir_.string()},
        {"PBD_STORE_URL", store_url_},
        {"PBD_GATEWAY_UPLOAD_LIMIT_BYTES", std::to_string(kUploadLimit)},
        {"PBD_GATEWAY_BODY_LIMIT_BYTES", "65536"},
        {"PBD_GATEWAY_PLAN_TIMEOUT_S", "3"},
        {"PBD_GATEWAY_START_JOB_TIMEOUT_S", "3"}};
    for (const auto& [k, v] : extra) env[k] = v;
    gw_ = std::make_unique<Process>(
        "gateway", std::vector<std::string>{std::string(PBD_BIN_DIR) + "/pbd-gateway"}, env,
        log_dir());
    httplib::Client cli("127.0.0.1", port_);
    ASSERT_TRUE(eventually([&] { return static_cast<bool>(cli.Get("/v1/health")); }, kGuard))
        << gw_->err();
  }
  void stop_gateway() {
    gw_->signal(SIGTERM);
    EXPECT_EQ(gw_->wait(kGuard), 0) << gw_->err();
    gw_.reset();
  }

  httplib::Client client(int read_timeout_s = 30) const {
    httplib::Client cli("127.0.0.1", port_);
    cli.set_read_timeout(read_timeout_s);
    return cli;
  }
  static httplib::Headers bearer(const std::string& token) {
    return {{"Authorization", "Bearer " + token}};
  }
  httplib::Result get(const std::string& path, const std::string& token = kReadToken) const {
    return client().Get(path, token.empty() ? httplib::Headers{} : bearer(token));
  }
  httplib::Result post_json(const std::string& path, const json& body,
                            const std::string& token = kSubmitToken) const {
    return client(30).Post(path, bearer(token), body.dump(), "application/json");
  }
  httplib::Result post_tar(const std::string& data, const std::string& token = kSubmitToken) const {
    return client(60).Post("/v1/demonstrations", bearer(token), data, "application/x-tar");
  }

  /// Checks status, JSON type and the body against the spec's schema for
  /// `spec_path` `method` `status`; returns the body.
  json expect_response(const httplib::Result& res, const std::string& spec_path,
                       const std::string& method, int status) {
    if (!res) {
      ADD_FAILURE() << "no answer: " << httplib::to_string(res.error());
      return nullptr;
    }
    EXPECT_EQ(res->status, status) << res->body;
    EXPECT_EQ(res->get_header_value("Content-Type"), "application/json") << spec_path;
    const json body = json::parse(res->body, nullptr, false);
    EXPECT_FALSE(body.is_discarded()) << res->body;
    if (body.is_discarded()) return nullptr;
    EXPECT_EQ(spec_.validate(spec_.response_schema(spec_path, method, res->status), body),
              std::vector<std::string>{})
        << method << " " << spec_path << " " << res->status << ": " << body.dump();
    return body;
  }
  /// An Error response with `code` and `field` (empty: null).
  void expect_error(const httplib::Result& res, const std::string& spec_path,
                    const std::string& method, int status, const std::string& code,
                    const std::string& field) {
    const json body = expect_response(res, spec_path, method, status);
    if (body.is_null()) return;
    EXPECT_EQ(body.at("error").at("code"), code) << body.dump();
    if (field.empty()) {
      EXPECT_TRUE(body.at("error").at("field").is_null()) << body.dump();
    } else {
      EXPECT_EQ(body.at("error").at("field"), field) << body.dump();
    }
  }

  static constexpr std::size_t kUploadLimit = 8 << 20;
  OpenApi spec_{PBD_OPENAPI_SPEC};
  JsonSchema task_schema_{fs::path(PBD_SCHEMA_DIR) / "task_model.schema.json"};
  JsonSchema scene_schema_{fs::path(PBD_SCHEMA_DIR) / "scene.schema.json"};
  dds::Participant participant_{test_domain()};
  fs::path dir_;
  fs::path jobs_dir_;
  std::string store_url_;
  int port_ = 0;
  std::unique_ptr<Process> gw_;
};

}  // namespace pbd::test
