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
// the test fills through learning's store.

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
#include <pqxx/pqxx>

#include "json_mutations.hpp"
#include "json_schema.hpp"
#include "openapi.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/common/config.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"
#include "pbd/store/model_store.hpp"
#include "postgres_server.hpp"
#include "process.hpp"
#include "sample_models.hpp"
#include "service_peer.hpp"
#include "test_env.hpp"

namespace pbd::test {
namespace {

namespace fs = std::filesystem;
namespace dds = pbd::common::dds;
using namespace std::chrono_literals;
using nlohmann::json;

constexpr auto kGuard = 30s;  // hang guard only

// Tokens of the test's token file.
const std::string kReadToken = "read-token-0123456789abcdef";
const std::string kSubmitToken = "submit-token-0123456789abcdef";
const std::string kBothToken = "both-token-0123456789abcdef";

std::uint32_t test_domain() {
  return static_cast<std::uint32_t>(
      common::Config::load(std::nullopt, common::process_env()).get_int("dds.domain"));
}

fs::path temp_dir() {
  std::string tmpl = (fs::temp_directory_path() / "pbd-gateway-test-XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp");
  return tmpl;
}

std::string file_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Entries of a directory (an empty jobs dir is "nothing stored").
std::vector<std::string> entries(const fs::path& dir) {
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
RawAnswer raw_http(int port, const std::string& request) {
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
const TestBundle& test_bundle() {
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

TEST_F(GatewayTest, TokensAndScopes) {
  // No token, a malformed header, an unknown token: 401 with WWW-Authenticate.
  auto res = get("/v1/models", "");
  expect_error(res, "/v1/models", "get", 401, "unauthorized", "Authorization");
  EXPECT_EQ(res->get_header_value("WWW-Authenticate"), "Bearer realm=\"pbd\"");
  res = client().Get("/v1/models", {{"Authorization", "Basic dXNlcjpwYXNz"}});
  expect_error(res, "/v1/models", "get", 401, "unauthorized", "Authorization");
  res = get("/v1/models", "not-a-known-token-0123456789");
  expect_error(res, "/v1/models", "get", 401, "unauthorized", "Authorization");
  EXPECT_NE(res->get_header_value("WWW-Authenticate").find("invalid_token"), std::string::npos);
  // A token without the scope: 403 naming the scope.
  res = post_json("/v1/tasks", {{"model_id", "model-1"}, {"scene", "current"}}, kReadToken);
  expect_error(res, "/v1/tasks", "post", 403, "forbidden", "Authorization");
  EXPECT_NE(res->get_header_value("WWW-Authenticate").find("scope=\"submit\""), std::string::npos);
  res = get("/v1/models", kSubmitToken);
  expect_error(res, "/v1/models", "get", 403, "forbidden", "Authorization");
  res = post_tar("x", kReadToken);
  expect_error(res, "/v1/demonstrations", "post", 403, "forbidden", "Authorization");
  // The right scopes pass; health and metrics are public.
  (void)expect_response(get("/v1/models", kReadToken), "/v1/models", "get", 200);
  (void)expect_response(get("/v1/models", kBothToken), "/v1/models", "get", 200);
  (void)expect_response(get("/v1/health", ""), "/v1/health", "get", 200);
  res = get("/metrics", "");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
}

TEST_F(GatewayTest, AuthOffIsExplicitAndAMissingTokenFileRefusesEveryone) {
  stop_gateway();
  start_gateway({{"PBD_GATEWAY_TOKEN_FILE", ""}});
  expect_error(get("/v1/models", kBothToken), "/v1/models", "get", 401, "unauthorized",
               "Authorization");
  (void)expect_response(get("/v1/health", ""), "/v1/health", "get", 200);
  stop_gateway();
  start_gateway({{"PBD_GATEWAY_TOKEN_FILE", ""}, {"PBD_GATEWAY_AUTH", "off"}});
  (void)expect_response(get("/v1/models", ""), "/v1/models", "get", 200);
  stop_gateway();
  // A bad token file stops the gateway at start with one line naming the line.
  std::ofstream(dir_ / "bad-tokens") << kReadToken << " read\nshort read\n";
  Process bad("bad-tokens", {std::string(PBD_BIN_DIR) + "/pbd-gateway"},
              {{"PBD_GATEWAY_LISTEN_PORT", std::to_string(free_port())},
               {"PBD_GATEWAY_TOKEN_FILE", (dir_ / "bad-tokens").string()}},
              log_dir());
  EXPECT_EQ(bad.wait(kGuard), 4) << bad.err();
  EXPECT_NE(bad.err().find("bad-tokens:2"), std::string::npos) << bad.err();
}

TEST_F(GatewayTest, ModelsListFiltersAndVersions) {
  const auto ids = [](const json& list) {
    std::set<std::string> s;
    for (const auto& m : list.at("models"))
      s.insert(m.at("id").get<std::string>() + "@" + std::to_string(m.at("version").get<int>()));
    return s;
  };
  json all = expect_response(get("/v1/models"), "/v1/models", "get", 200);
  EXPECT_EQ(all.at("models").size(), 8U) << "latest versions only";
  EXPECT_EQ(ids(all).count("model-3@2"), 1U);
  EXPECT_EQ(ids(all).count("model-3@1"), 0U);
  EXPECT_EQ(all.at("limit"), 100);

  json every = expect_response(get("/v1/models?all_versions=true"), "/v1/models", "get", 200);
  EXPECT_EQ(every.at("models").size(), 9U);
  EXPECT_EQ(ids(expect_response(get("/v1/models?action=pour"), "/v1/models", "get", 200)),
            (std::set<std::string>{"model-0@1", "model-5@1"}));
  EXPECT_EQ(
      expect_response(get("/v1/models?hand=left"), "/v1/models", "get", 200).at("models").size(),
      4U);
  // "rice" is object 0 of n = 2, 7 and object 1 of n = 1, 6; taken by the right hand in 2 and 6.
  EXPECT_EQ(
      ids(expect_response(get("/v1/models?object=rice&hand=right"), "/v1/models", "get", 200)),
      (std::set<std::string>{"model-2@1", "model-6@1"}));
  EXPECT_EQ(ids(expect_response(get("/v1/models?demonstration=demo-7"), "/v1/models", "get", 200)),
            (std::set<std::string>{"model-7@1"}));
  json page = expect_response(get("/v1/models?limit=3&offset=2"), "/v1/models", "get", 200);
  ASSERT_EQ(page.at("models").size(), 3U);
  EXPECT_EQ(page.at("models")[0].at("id"), all.at("models")[2].at("id"));
  const std::string t_mid = all.at("models")[4].at("created_at").get<std::string>();
  json after = expect_response(get("/v1/models?created_after=" + t_mid), "/v1/models", "get", 200);
  for (const auto& m : after.at("models")) EXPECT_GT(m.at("created_at").get<std::string>(), t_mid);
  EXPECT_LT(after.at("models").size(), 8U);

  // Bad filters name the parameter.
  expect_error(get("/v1/models?action=juggle"), "/v1/models", "get", 400, "bad_request", "action");
  expect_error(get("/v1/models?hand=third"), "/v1/models", "get", 400, "bad_request", "hand");
  expect_error(get("/v1/models?limit=0"), "/v1/models", "get", 400, "bad_request", "limit");
  expect_error(get("/v1/models?created_after=yesterday"), "/v1/models", "get", 400, "bad_request",
               "created_after");
  expect_error(get("/v1/models?colour=red"), "/v1/models", "get", 400, "bad_request", "colour");

  // One model: latest, a version, its versions; each a valid task model.
  json latest = expect_response(get("/v1/models/model-3"), "/v1/models/{id}", "get", 200);
  EXPECT_EQ(latest.at("version"), 2);
  EXPECT_EQ(task_schema_.validate(latest), std::vector<std::string>{});
  EXPECT_EQ(api::to_json(api::task_model_from_json(latest)), latest)
      << "the codec reads it back unchanged";
  json v1 = expect_response(get("/v1/models/model-3?version=1"), "/v1/models/{id}", "get", 200);
  EXPECT_EQ(v1.at("version"), 1);
  EXPECT_EQ(v1.at("name"), sample_model(3).name);
  expect_error(get("/v1/models/model-3?version=7"), "/v1/models/{id}", "get", 404, "not_found",
               "version");
  expect_error(get("/v1/models/model-3?version=x"), "/v1/models/{id}", "get", 400, "bad_request",
               "version");
  expect_error(get("/v1/models/no-such-model"), "/v1/models/{id}", "get", 404, "not_found", "id");
  json versions =
      expect_response(get("/v1/models/model-3/versions"), "/v1/models/{id}/versions", "get", 200);
  ASSERT_EQ(versions.at("versions").size(), 2U);
  EXPECT_EQ(versions.at("versions")[0].at("version"), 1);
  EXPECT_EQ(versions.at("versions")[1].at("version"), 2);
  expect_error(get("/v1/models/no-such-model/versions"), "/v1/models/{id}/versions", "get", 404,
               "not_found", "id");
  // The gateway keeps what it served; a version stored or deleted by another
  // process shows at once.
  for (int i = 0; i < 3; ++i) (void)get("/v1/models/model-3");
  {
    auto store = store::open_sqlite_store(dir_ / "models.db");
    ASSERT_TRUE(store->put(sample_model(3, 1)));  // model-3 version 3, one step
  }
  json v3 = expect_response(get("/v1/models/model-3"), "/v1/models/{id}", "get", 200);
  EXPECT_EQ(v3.at("version"), 3);
  EXPECT_EQ(v3.at("actions").size(), 2U);
  {
    auto store = store::open_sqlite_store(dir_ / "models.db");
    ASSERT_EQ(store->remove("model-3", 3), 1);
  }
  EXPECT_EQ(expect_response(get("/v1/models/model-3"), "/v1/models/{id}", "get", 200).at("version"),
            2);
  expect_error(get("/v1/models/model-3?version=3"), "/v1/models/{id}", "get", 404, "not_found",
               "version");
  // Wrong methods are 405 naming the allowed ones.
  auto res = client().Delete("/v1/models/model-3", bearer(kBothToken));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 405);
  EXPECT_EQ(res->get_header_value("Allow"), "GET");
}

// The gateway on a real PostgreSQL store (as the containers deploy it),
// whose change token comes from commit notifications (ARCHITECTURE.md,
// model store). A server for the whole program, started on first use.
class GatewayPostgresTest : public GatewayTest {
 protected:
  static PostgresServer* server() {
    static std::unique_ptr<PostgresServer> s = [] {
      const auto bin = postgres_bin_dir();
      return bin.empty() ? nullptr : std::make_unique<PostgresServer>(bin);
    }();
    return s.get();
  }
  void SetUp() override {
    if (server() == nullptr) {
      const char* allow = std::getenv("PBD_SKIP_POSTGRES");
      if (allow != nullptr && std::string(allow) == "1")
        GTEST_SKIP() << "no PostgreSQL server binaries";
      FAIL()
          << "no PostgreSQL server binaries; set PBD_SKIP_POSTGRES=1 to skip the PostgreSQL tests";
    }
    GatewayTest::SetUp();
  }
  std::string make_store() override {
    connection_ = server()->create_database();
    return "postgresql:" + connection_;
  }
  /// Backend pids of the connections that LISTEN for the store's commits.
  std::vector<int> listeners() const {
    pqxx::connection c(connection_);
    pqxx::nontransaction n(c);
    std::vector<int> pids;
    for (const auto& row : n.exec("SELECT pid FROM pg_stat_activity WHERE query = 'LISTEN "
                                  "pbd_store' AND datname = current_database()"))
      pids.push_back(row[0].as<int>());
    return pids;
  }
  std::string connection_;
};

// A version stored or deleted by another process shows (once its commit
// notification reached the gateway); a model a job reports stored shows at
// once even when that notification has not arrived: here the gateway's
// listening backend is stopped (SIGSTOP), so no notification reaches it,
// and only the job board's change count can tell the gateway.
TEST_F(GatewayPostgresTest, StoredModelsShowAndAJobsModelShowsAtOnce) {
  StatePublisher pub(participant_);
  EXPECT_EQ(expect_response(get("/v1/models/model-3"), "/v1/models/{id}", "get", 200).at("version"),
            2);
  const auto gateway_listener = listeners();  // before this test opens a store of its own
  ASSERT_EQ(gateway_listener.size(), 1U) << "the gateway's one store connection listens";
  auto store = store::open_store(store_url_);
  ASSERT_TRUE(store->put(sample_model(3, 1)));  // model-3 version 3
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/v1/models/model-3");
        return r && r->status == 200 && json::parse(r->body).at("version") == 3;
      },
      kGuard))
      << "another process's version";
  ASSERT_EQ(store->remove("model-3", 3), 1);
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/v1/models/model-3?version=3");
        return r && r->status == 404;
      },
      kGuard))
      << "another process's delete";
  EXPECT_EQ(expect_response(get("/v1/models/model-3"), "/v1/models/{id}", "get", 200).at("version"),
            2);

  ASSERT_EQ(::kill(gateway_listener[0], SIGSTOP), 0) << std::strerror(errno);
  // No ASSERT until SIGCONT: a stopped backend would hold up the server's shutdown.
  EXPECT_TRUE(store->put(sample_model(3, 2)));  // model-3 version 4, unheard of
  const bool unheard =
      get("/v1/models/model-3") && json::parse(get("/v1/models/model-3")->body).at("version") == 2;
  pub.job("job-pg", "succeeded", 1.0, "stored model-3 version 4", "model-3", 4);
  const bool reported = eventually(
      [&] {
        auto r = get("/v1/jobs/job-pg");
        return r && r->status == 200;
      },
      kGuard);
  const auto after_job = get("/v1/models/model-3");
  ASSERT_EQ(::kill(gateway_listener[0], SIGCONT), 0) << std::strerror(errno);
  EXPECT_TRUE(unheard) << "with its listener stopped the gateway still served version 2 (else this "
                          "test shows nothing)";
  ASSERT_TRUE(reported);
  ASSERT_TRUE(after_job);
  EXPECT_EQ(json::parse(after_job->body).at("version"), 4) << "the job said version 4 was stored";
}

TEST_F(GatewayTest, JobStatusAndItsEventStream) {
  StatePublisher pub(participant_);
  expect_error(get("/v1/jobs/job-a"), "/v1/jobs/{id}", "get", 404, "not_found", "id");
  expect_error(get("/v1/jobs/job-a/events"), "/v1/jobs/{id}/events", "get", 404, "not_found", "id");
  pub.job("job-a", "playing", 0.25, "playing the bundle");
  json job;
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/v1/jobs/job-a");
        return r && r->status == 200;
      },
      kGuard));
  job = expect_response(get("/v1/jobs/job-a"), "/v1/jobs/{id}", "get", 200);
  EXPECT_EQ(job.at("state"), "playing");
  EXPECT_DOUBLE_EQ(job.at("progress").get<double>(), 0.25);
  EXPECT_EQ(job.at("detail").at("gestures"), 4);
  EXPECT_TRUE(job.at("model").is_null());
  EXPECT_EQ(job.at("links").at("events"), "/v1/jobs/job-a/events");

  // Follow the stream while the job advances; it ends after "succeeded".
  std::mutex mu;
  std::vector<json> events;
  std::string content_type;
  std::atomic<bool> ended{false};
  std::thread reader([&] {
    auto cli = client(20);
    std::string buffer;
    auto res = cli.Get(
        "/v1/jobs/job-a/events", bearer(kReadToken),
        [&](const httplib::Response& r) {
          content_type = r.get_header_value("Content-Type");
          return true;
        },
        [&](const char* data, std::size_t len) {
          buffer.append(data, len);
          for (auto end = buffer.find("\n\n"); end != std::string::npos;
               end = buffer.find("\n\n")) {
            std::istringstream lines(buffer.substr(0, end));
            buffer.erase(0, end + 2);
            std::string line;
            std::string event;
            std::string data_line;
            while (std::getline(lines, line)) {
              if (line.rfind("event: ", 0) == 0) event = line.substr(7);
              if (line.rfind("data: ", 0) == 0) data_line = line.substr(6);
            }
            if (event.empty()) continue;
            EXPECT_EQ(event, "job");
            std::lock_guard lock(mu);
            events.push_back(json::parse(data_line));
          }
          return true;
        });
    EXPECT_TRUE(res) << httplib::to_string(res.error());
    ended = true;
  });
  ASSERT_TRUE(eventually(
      [&] {
        std::lock_guard lock(mu);
        return !events.empty();
      },
      kGuard));
  pub.job("job-a", "analysing", 0.6, "analysing attention point 2");
  ASSERT_TRUE(eventually(
      [&] {
        std::lock_guard lock(mu);
        return events.size() >= 2;
      },
      kGuard));
  pub.job("job-a", "succeeded", 1.0, "stored", "model-pour", 3);
  ASSERT_TRUE(eventually([&] { return ended.load(); }, kGuard))
      << "the stream ends after succeeded";
  reader.join();
  EXPECT_EQ(content_type, "text/event-stream");
  ASSERT_EQ(events.size(), 3U);
  EXPECT_EQ(events[0].at("state"), "playing");
  EXPECT_EQ(events[1].at("state"), "analysing");
  EXPECT_EQ(events[2].at("state"), "succeeded");
  for (const auto& e : events)
    EXPECT_EQ(spec_.validate(spec_.schema("Job"), e), std::vector<std::string>{}) << e.dump();
  EXPECT_EQ(events[2].at("model"), (json{{"id", "model-pour"}, {"version", 3}}));

  // A finished job's stream is its last status, then the end.
  auto res = client().Get("/v1/jobs/job-a/events", bearer(kReadToken));
  ASSERT_TRUE(res);
  EXPECT_EQ(std::count(res->body.begin(), res->body.end(), '\n'), 4) << res->body;
  EXPECT_NE(res->body.find("\"succeeded\""), std::string::npos);
}

TEST_F(GatewayTest, JobsOfAGoneLearningAreMarkedUntilItPublishesAgain) {
  auto pub = std::make_unique<StatePublisher>(participant_);
  pub->job("job-k", "analysing", 0.5, "analysing attention point 1");
  pub->job("job-f", "succeeded", 1.0, "stored", "model-k", 1);
  const auto job = [&](const std::string& id) {
    auto r = get("/v1/jobs/" + id);
    return r && r->status == 200 ? json::parse(r->body) : json::object();
  };
  ASSERT_TRUE(eventually(
      [&] { return job("job-k").value("state", "") == "analysing" && !job("job-f").empty(); },
      kGuard));
  EXPECT_TRUE(job("job-k").at("learning_alive").get<bool>());

  // The writer goes as it would with pbd-learning's process: the unfinished
  // job is marked, its state and stage kept; the finished one is left alone.
  pub.reset();
  ASSERT_TRUE(eventually([&] { return !job("job-k").value("learning_alive", true); }, kGuard));
  const json gone = expect_response(get("/v1/jobs/job-k"), "/v1/jobs/{id}", "get", 200);
  EXPECT_EQ(gone.at("state"), "analysing");
  EXPECT_EQ(gone.at("stage"), "analysing attention point 1");
  EXPECT_TRUE(job("job-f").at("learning_alive").get<bool>());

  // A restarted learning resumes the job.
  pub = std::make_unique<StatePublisher>(participant_);
  pub->job("job-k", "analysing", 0.7, "analysing attention point 2");
  ASSERT_TRUE(eventually([&] { return job("job-k").value("progress", 0.0) > 0.65; }, kGuard));
  EXPECT_TRUE(job("job-k").at("learning_alive").get<bool>());
}

TEST_F(GatewayTest, ServedReportCarriesThePlansOfItsModel) {
  const fs::path job = jobs_dir_ / "job-p";
  fs::create_directories(job);
  std::ofstream(job / "report.html") << "<html><body><h1>Job job-p</h1></body></html>";
  StatePublisher pub(participant_);
  pub.job("job-p", "succeeded", 1.0, "stored", "model-p", 2);
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/v1/jobs/job-p");
        return r && r->status == 200 && json::parse(r->body).at("model").is_object();
      },
      kGuard));
  auto res = get("/v1/jobs/job-p/report/");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_NE(res->body.find("Plans made from this task</h2>\n<p>None yet"), std::string::npos)
      << res->body;

  const json plan = {{"model", {{"id", "model-p"}, {"version", 2}, {"name", "pour"}}},
                     {"scene_source", "request"},
                     {"complete", true},
                     {"fallbacks", {"dropped hand: out of reach"}},
                     {"binding", json::array()},
                     {"actions", json::array()},
                     {"execution", nullptr}};
  pub.plan("plan-p1", plan);
  json other = plan;
  other["model"]["version"] = 1;
  pub.plan("plan-old", other);
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/v1/plans/plan-old");
        return r && r->status == 200 && get("/v1/plans/plan-p1")->status == 200;
      },
      kGuard));
  res = get("/v1/jobs/job-p/report/");
  ASSERT_TRUE(res);
  EXPECT_NE(res->body.find("href='/v1/plans/plan-p1'"), std::string::npos) << res->body;
  EXPECT_NE(res->body.find("dropped hand: out of reach"), std::string::npos);
  EXPECT_EQ(res->body.find("plan-old"), std::string::npos)
      << "a plan of another version is not this job's";
  EXPECT_EQ(res->body.rfind("</body></html>"), res->body.size() - 14)
      << "the section goes inside the page";
}

TEST_F(GatewayTest, ReportIsServedWithoutPathTraversal) {
  const fs::path job = jobs_dir_ / "job-r";
  fs::create_directories(job / "ap-0");
  std::ofstream(job / "report.html") << "<html><img src=\"ap-0/frame.png\"></html>";
  const std::string png = std::string("\x89PNG\r\n\x1a\n", 8) + std::string(100, '\x01');
  std::ofstream(job / "ap-0" / "frame.png", std::ios::binary) << png;
  std::ofstream(jobs_dir_ / "secret.txt") << "not for you";
  std::ofstream(dir_ / "outside.txt") << "not for you either";
  fs::create_symlink(dir_ / "outside.txt", job / "leak.txt");

  auto res = get("/v1/jobs/job-r/report");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 301);
  EXPECT_EQ(res->get_header_value("Location"), "/v1/jobs/job-r/report/");
  res = get("/v1/jobs/job-r/report/");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(res->body, file_text(job / "report.html"));
  res = get("/v1/jobs/job-r/report/ap-0/frame.png");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(res->body, png);
  for (const std::string bad :
       {"/v1/jobs/job-r/report/%2e%2e/secret.txt", "/v1/jobs/job-r/report/..%2fsecret.txt",
        "/v1/jobs/job-r/report/../secret.txt", "/v1/jobs/job-r/report/leak.txt",
        "/v1/jobs/job-r/report/.hidden", "/v1/jobs/job-r/report/ap-0/missing.png",
        "/v1/jobs/job-r/report/%2fetc%2fpasswd"}) {
    res = get(bad);
    ASSERT_TRUE(res) << bad;
    EXPECT_EQ(res->status, 404) << bad << ": " << res->body;
    EXPECT_EQ(res->body.find("not for you"), std::string::npos) << bad;
  }
  res = get("/v1/jobs/..%2f..%2fetc/report/passwd");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404) << res->body;
  expect_error(get("/v1/jobs/job..r/report/"), "/v1/jobs/{id}/report/{path}", "get", 404,
               "not_found", "id");
  expect_error(get("/v1/jobs/job-none/report/"), "/v1/jobs/{id}/report/{path}", "get", 404,
               "not_found", "id");
  expect_error(get("/v1/jobs/job-r/report/", ""), "/v1/jobs/{id}/report/{path}", "get", 401,
               "unauthorized", "Authorization");
}

TEST_F(GatewayTest, UploadStartsAJob) {
  const auto& bundle = test_bundle();
  std::mutex mu;
  std::vector<std::array<std::string, 3>> requests;  // job_id, bundle_path, job_dir
  StartJobPeer learning(
      participant_, common::kStartJobService,
      [&](const pbd_msgs_srv_dds__StartJob_Request_& rq, pbd_msgs_srv_dds__StartJob_Response_& rp) {
        std::lock_guard lock(mu);
        requests.push_back(
            {common::str(rq.job_id), common::str(rq.bundle_path), common::str(rq.job_dir)});
        rp.status = 0;
        rp.message = const_cast<char*>("");
        rp.field = const_cast<char*>("");
      });
  const json job =
      expect_response(post_tar(file_text(bundle.tar)), "/v1/demonstrations", "post", 202);
  ASSERT_FALSE(job.is_null());
  const std::string id = job.at("id");
  EXPECT_EQ(job.at("state"), "queued");
  EXPECT_EQ(job.at("detail").at("bundle").at("task"), "pour");
  ASSERT_EQ(requests.size(), 1U);
  EXPECT_EQ(requests[0][0], id);
  EXPECT_EQ(fs::path(requests[0][2]), fs::absolute(jobs_dir_ / id));
  EXPECT_TRUE(fs::exists(fs::path(requests[0][1]) / "manifest.json")) << requests[0][1];
  EXPECT_EQ(file_text(fs::path(requests[0][1]) / "manifest.json"),
            file_text(bundle.dir / "manifest.json"));
  EXPECT_FALSE(fs::exists(jobs_dir_ / id / "upload.tar")) << "the upload is removed once unpacked";
  // The job shows learning's status once it publishes one.
  StatePublisher pub(participant_);
  pub.job(id, "playing", 0.1, "playing");
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/v1/jobs/" + id);
        return r && r->status == 200 && json::parse(r->body).at("state") == "playing";
      },
      kGuard));
  (void)expect_response(get("/v1/jobs/" + id), "/v1/jobs/{id}", "get", 200);
}

TEST_F(GatewayTest, BadUploadsAreRefusedAndNothingIsStored) {
  const auto& bundle = test_bundle();
  std::atomic<int> started{0};
  StartJobPeer learning(
      participant_, common::kStartJobService,
      [&](const pbd_msgs_srv_dds__StartJob_Request_&, pbd_msgs_srv_dds__StartJob_Response_& rp) {
        ++started;
        rp.message = const_cast<char*>("");
        rp.field = const_cast<char*>("");
      });
  const std::string tar = file_text(bundle.tar);
  // Truncated archive.
  auto res = post_tar(tar.substr(0, tar.size() / 2));
  json body = expect_response(res, "/v1/demonstrations", "post", 400);
  EXPECT_EQ(body.at("error").at("code"), "bad_bundle");
  EXPECT_TRUE(body.at("error").at("field").is_string())
      << "names the entry where the archive breaks off";
  EXPECT_NE(body.at("error").at("message").get<std::string>().find("runcated"), std::string::npos)
      << body.dump();
  EXPECT_EQ(res->body.find(jobs_dir_.string()), std::string::npos)
      << "no server paths in errors: " << res->body;
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // Not a tar at all.
  expect_response(post_tar(std::string(4096, 'z')), "/v1/demonstrations", "post", 400);
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // A manifest of an unknown format version: named by file and field.
  const fs::path edited = dir_ / "v7";
  fs::copy(bundle.dir, edited, fs::copy_options::recursive);
  json manifest = json::parse(file_text(edited / "manifest.json"));
  manifest["format_version"] = 7;
  std::ofstream(edited / "manifest.json") << manifest.dump();
  bundle::write_bundle_tar(edited, dir_ / "v7.tar");
  res = post_tar(file_text(dir_ / "v7.tar"));
  expect_error(res, "/v1/demonstrations", "post", 400, "bad_bundle",
               "manifest.json:format_version");
  EXPECT_NE(json::parse(res->body).at("error").at("message").get<std::string>().find("7"),
            std::string::npos);
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // Over the size limit, with a Content-Length: refused before the body is
  // read (the client has sent only part of it) ...
  const auto error_of = [&](const RawAnswer& a) {
    const json body = json::parse(a.body, nullptr, false);
    EXPECT_EQ(spec_.validate(spec_.schema("Error"), body), std::vector<std::string>{}) << a.body;
    return body.is_discarded() ? json() : body.at("error");
  };
  const std::string upload_head =
      "POST /v1/demonstrations HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/x-tar\r\n";
  RawAnswer raw = raw_http(port_, upload_head + "Authorization: Bearer " + kSubmitToken +
                                      "\r\nContent-Length: " + std::to_string(kUploadLimit + 1) +
                                      "\r\n\r\n" + std::string(65536, 'x'));
  EXPECT_EQ(raw.status, 413) << raw.head;
  EXPECT_EQ(error_of(raw).value("field", ""), "body");
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // ... and with "Expect: 100-continue" (curl's way), before the client sends it.
  raw = raw_http(port_, upload_head + "Authorization: Bearer " + kSubmitToken +
                            "\r\nContent-Length: " + std::to_string(kUploadLimit + 1) +
                            "\r\nExpect: 100-continue\r\n\r\n");
  EXPECT_EQ(raw.status, 413) << raw.head;
  raw = raw_http(port_, upload_head + "Content-Length: 1000\r\nExpect: 100-continue\r\n\r\n");
  EXPECT_EQ(raw.status, 401) << raw.head;
  EXPECT_EQ(error_of(raw).value("field", ""), "Authorization");
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // ... and chunked, without one (refused while streaming).
  const std::string big(kUploadLimit + 1, 'x');
  auto cli = client(60);
  res = cli.Post(
      "/v1/demonstrations", bearer(kSubmitToken),
      [&](std::size_t offset, httplib::DataSink& sink) {
        if (offset >= big.size()) {
          sink.done();
          return true;
        }
        const std::size_t n = std::min<std::size_t>(1 << 16, big.size() - offset);
        return sink.write(big.data() + offset, n);
      },
      "application/x-tar");
  if (res) {  // the gateway may close before the client has read the answer
    expect_error(res, "/v1/demonstrations", "post", 413, "payload_too_large", "body");
  }
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // Wrong content type, empty body, bad rate (small bodies: refused unread).
  const std::string small = tar.substr(0, 1024);
  expect_error(client().Post("/v1/demonstrations", bearer(kSubmitToken), small, "application/json"),
               "/v1/demonstrations", "post", 415, "unsupported_media_type", "Content-Type");
  expect_error(post_tar(""), "/v1/demonstrations", "post", 400, "bad_bundle", "body");
  expect_error(client().Post("/v1/demonstrations?rate=fast", bearer(kSubmitToken), small,
                             "application/x-tar"),
               "/v1/demonstrations", "post", 400, "bad_request", "rate");
  EXPECT_TRUE(entries(jobs_dir_).empty());
  EXPECT_EQ(started.load(), 0) << "no bad bundle reached learning";
  // The gateway still serves.
  (void)expect_response(get("/v1/health", ""), "/v1/health", "get", 200);
}

TEST_F(GatewayTest, UploadWhileLearningIsDownIs503AndStoresNothing) {
  const auto res = post_tar(file_text(test_bundle().tar));
  expect_error(res, "/v1/demonstrations", "post", 503, "unavailable", "");
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // Learning refusing the job: its field comes back.
  StartJobPeer learning(
      participant_, common::kStartJobService,
      [](const pbd_msgs_srv_dds__StartJob_Request_&, pbd_msgs_srv_dds__StartJob_Response_& rp) {
        rp.status = 1;
        rp.message = const_cast<char*>("rate 0 is not allowed here");
        rp.field = const_cast<char*>("rate");
      });
  expect_error(post_tar(file_text(test_bundle().tar)), "/v1/demonstrations", "post", 400,
               "bad_bundle", "rate");
  EXPECT_TRUE(entries(jobs_dir_).empty());
}

TEST_F(GatewayTest, TasksArePlannedByMotion) {
  std::mutex mu;
  std::vector<std::pair<std::string, json>> requests;
  std::string reply_json;  // must outlive the handler (the reply points into it)
  std::atomic<int> status{0};
  PlanTaskPeer motion(
      participant_, common::kPlanTaskService,
      [&](const pbd_msgs_srv_dds__PlanTask_Request_& rq, pbd_msgs_srv_dds__PlanTask_Response_& rp) {
        std::lock_guard lock(mu);
        requests.emplace_back(common::str(rq.plan_id), json::parse(common::str(rq.request_json)));
        reply_json =
            json{
                {"plan_id", common::str(rq.plan_id)}, {"arm", "left"}, {"fallbacks", {"other_arm"}}}
                .dump();
        rp.status = status.load();
        rp.message = const_cast<char*>(status == 0 ? "" : "the scene has no cup");
        rp.field = const_cast<char*>(status == 0 ? "" : "scene.objects");
        rp.plan_json = const_cast<char*>(status == 0 ? reply_json.c_str() : "");
      });
  // A stored model in the current scene.
  json plan =
      expect_response(post_json("/v1/tasks", {{"model_id", "model-3"}, {"scene", "current"}}),
                      "/v1/tasks", "post", 201);
  ASSERT_FALSE(plan.is_null());
  ASSERT_EQ(requests.size(), 1U);
  EXPECT_EQ(requests[0].first, plan.at("id"));
  EXPECT_EQ(requests[0].second, (json{{"model_id", "model-3"}, {"scene", "current"}}));
  EXPECT_EQ(plan.at("state"), "planned");
  EXPECT_EQ(plan.at("plan").at("arm"), "left");
  json again = expect_response(get("/v1/plans/" + plan.at("id").get<std::string>()),
                               "/v1/plans/{id}", "get", 200);
  EXPECT_EQ(again.at("plan"), plan.at("plan"));

  // An inline model (from another machine) and a scene description.
  const json model = api::to_json(sample_model(11));
  const json scene = {
      {"objects", {{{"id", "cup-1"}, {"label", "cup"}, {"position", {0.1, 0.2, 0.0}}}}}};
  plan = expect_response(post_json("/v1/tasks",
                                   {
                                       {"model", model},
                                       {"scene", scene},
                                   }),
                         "/v1/tasks", "post", 201);
  ASSERT_EQ(requests.size(), 2U);
  EXPECT_EQ(requests[1].second.at("model").at("id"), "model-11");
  EXPECT_EQ(scene_schema_.validate(requests[1].second.at("scene")), std::vector<std::string>{});

  // Bad requests are told by the gateway, without asking motion.
  json bad_model = model;
  bad_model["actions"][0]["hand"]["value"] = "third";
  expect_error(post_json("/v1/tasks", {{"model", bad_model}, {"scene", "current"}}), "/v1/tasks",
               "post", 400, "bad_model", "model.actions[0].hand.value");
  expect_error(post_json("/v1/tasks", {{"model_id", "no-such-model"}, {"scene", "current"}}),
               "/v1/tasks", "post", 400, "unknown_model", "model_id");
  expect_error(
      post_json("/v1/tasks", {{"model_id", "model-3"}, {"version", 9}, {"scene", "current"}}),
      "/v1/tasks", "post", 400, "unknown_model", "version");
  expect_error(
      post_json("/v1/tasks", {{"model_id", "model-3"}, {"model", model}, {"scene", "current"}}),
      "/v1/tasks", "post", 400, "bad_request", "model_id");
  expect_error(post_json("/v1/tasks", {{"model_id", "model-3"}}), "/v1/tasks", "post", 400,
               "bad_request", "scene");
  expect_error(post_json("/v1/tasks", {{"model_id", "model-3"}, {"scene", "yesterday"}}),
               "/v1/tasks", "post", 400, "bad_request", "scene");
  json bad_scene = scene;
  bad_scene["objects"][0]["position"] = {0.1, 0.2};
  expect_error(post_json("/v1/tasks", {{"model_id", "model-3"}, {"scene", bad_scene}}), "/v1/tasks",
               "post", 400, "bad_scene", "scene.objects[0].position");
  expect_error(
      post_json("/v1/tasks", {{"model_id", "model-3"}, {"scene", "current"}, {"speed", 2}}),
      "/v1/tasks", "post", 400, "bad_request", "speed");
  expect_error(client().Post("/v1/tasks", bearer(kSubmitToken), "{not json", "application/json"),
               "/v1/tasks", "post", 400, "bad_request", "body");
  expect_error(
      client().Post("/v1/tasks", bearer(kSubmitToken), std::string(70000, ' '), "application/json"),
      "/v1/tasks", "post", 413, "payload_too_large", "body");
  const std::string chunked = json{{"model_id", "model-3"}, {"scene", "current"}}.dump();
  char size_line[16];
  std::snprintf(size_line, sizeof size_line, "%zx\r\n", chunked.size());
  const RawAnswer raw = raw_http(
      port_, "POST /v1/tasks HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " + kSubmitToken +
                 "\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n" +
                 size_line + chunked + "\r\n0\r\n\r\n");
  EXPECT_EQ(raw.status, 411) << raw.head;
  const json length_required = json::parse(raw.body, nullptr, false);
  EXPECT_EQ(spec_.validate(spec_.response_schema("/v1/tasks", "post", 411), length_required),
            std::vector<std::string>{});
  EXPECT_EQ(length_required.at("error").at("field"), "Content-Length") << raw.body;
  EXPECT_EQ(requests.size(), 2U) << "none of these reached motion";

  // Motion refusing the task: 422 with its field; the plan shows as failed.
  status = 1;
  const json refused =
      expect_response(post_json("/v1/tasks", {{"model_id", "model-3"}, {"scene", "current"}}),
                      "/v1/tasks", "post", 422);
  EXPECT_EQ(refused.at("error").at("field"), "scene.objects");
  const std::string failed_id = requests.back().first;
  json failed = expect_response(get("/v1/plans/" + failed_id), "/v1/plans/{id}", "get", 200);
  EXPECT_EQ(failed.at("state"), "failed");
  EXPECT_EQ(failed.at("error").at("code"), "bad_task");

  // A plan motion published on its topic (e.g. before this gateway started).
  StatePublisher pub(participant_);
  pub.plan("plan-ext", {{"arm", "right"}});
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/v1/plans/plan-ext");
        return r && r->status == 200;
      },
      kGuard));
  json ext = expect_response(get("/v1/plans/plan-ext"), "/v1/plans/{id}", "get", 200);
  EXPECT_EQ(ext.at("plan").at("arm"), "right");
  expect_error(get("/v1/plans/plan-none"), "/v1/plans/{id}", "get", 404, "not_found", "id");
}

// Seeded mutations of a valid task request (an inline model plus a scene
// description): each is answered 201 (planned) or 400 with the spec's error
// body naming a field, never 500, and the gateway keeps answering.
TEST_F(GatewayTest, MutatedTaskRequestsAreAnsweredByName) {
  std::string reply_json;
  PlanTaskPeer motion(
      participant_, common::kPlanTaskService,
      [&](const pbd_msgs_srv_dds__PlanTask_Request_& rq, pbd_msgs_srv_dds__PlanTask_Response_& rp) {
        reply_json = json{{"plan_id", common::str(rq.plan_id)}, {"arm", "left"}}.dump();
        rp.message = const_cast<char*>("");
        rp.field = const_cast<char*>("");
        rp.plan_json = const_cast<char*>(reply_json.c_str());
      });
  const json request = {
      {"model", api::to_json(sample_model(11))},
      {"scene",
       {{"objects", {{{"id", "cup-1"}, {"label", "cup"}, {"position", {0.1, 0.2, 0.0}}}}}}}};
  test::JsonMutations mutations(request, 1215);
  std::map<int, int> statuses;
  for (int trial = 0; trial < 300; ++trial) {
    const std::string body = mutations.next();
    const auto res = client().Post("/v1/tasks", bearer(kSubmitToken), body, "application/json");
    ASSERT_TRUE(res) << "trial " << trial << ": no answer to " << body;
    ++statuses[res->status];
    if (res->status == 201) continue;
    const json answer = expect_response(res, "/v1/tasks", "post", 400);
    if (answer.is_null()) continue;
    EXPECT_TRUE(answer.at("error").at("field").is_string())
        << "trial " << trial << ": " << answer.dump();
  }
  EXPECT_GT(statuses[201], 10);
  EXPECT_GT(statuses[400], 150);
  EXPECT_EQ(statuses[201] + statuses[400], 300);
  expect_response(get("/v1/models"), "/v1/models", "get", 200);
}

TEST_F(GatewayTest, TaskWhileMotionIsDownIs503) {
  expect_error(post_json("/v1/tasks", {{"model_id", "model-3"}, {"scene", "current"}}), "/v1/tasks",
               "post", 503, "unavailable", "");
  // A motion that answers too late: 504 after gateway.plan_timeout_s (3 s here).
  PlanTaskPeer slow(
      participant_, common::kPlanTaskService,
      [](const pbd_msgs_srv_dds__PlanTask_Request_&, pbd_msgs_srv_dds__PlanTask_Response_& rp) {
        std::this_thread::sleep_for(5s);
        rp.message = const_cast<char*>("");
        rp.field = const_cast<char*>("");
        rp.plan_json = const_cast<char*>("{}");
      });
  expect_error(post_json("/v1/tasks", {{"model_id", "model-3"}, {"scene", "current"}}), "/v1/tasks",
               "post", 504, "timeout", "");
}

TEST_F(GatewayTest, SceneFromPerception) {
  expect_error(get("/v1/scene"), "/v1/scene", "get", 404, "not_found", "");
  StatePublisher pub(participant_);
  const json scene = {
      {"objects",
       {{{"id", "cup-1"}, {"label", "cup"}, {"position", {0.1, 0.2, 0.0}}, {"yaw", 0.5}}}},
      {"revision", 4}};
  pub.scene(scene, 4);
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/v1/scene");
        return r && r->status == 200;
      },
      kGuard));
  const json got = expect_response(get("/v1/scene"), "/v1/scene", "get", 200);
  EXPECT_EQ(got.at("scene"), scene);
  EXPECT_EQ(got.at("revision"), 4);
  EXPECT_EQ(scene_schema_.validate(got.at("scene")), std::vector<std::string>{});
}

TEST_F(GatewayTest, MetricsCountRequestsAndJobs) {
  StatePublisher pub(participant_);
  pub.job("job-m1", "succeeded", 1.0, "stored", "model-x", 1);
  pub.job("job-m2", "failed", 0.4, "", "", 0, "glove stream ended early");
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/v1/jobs/job-m2");
        return r && r->status == 200;
      },
      kGuard));
  for (int i = 0; i < 5; ++i) (void)get("/v1/models/model-1");
  (void)get("/v1/models/no-such");
  (void)get("/v1/models", "");
  // A request is counted after its answer went out: wait for the last one.
  std::string body;
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/metrics", "");
        body = r ? r->body : "";
        return body.find(R"(route="/v1/models",status="401"} 1)") != std::string::npos &&
               body.find(R"(route="/v1/models/{id}",status="404"} 1)") != std::string::npos &&
               body.find(R"(route="/v1/models/{id}",status="200"} 5)") != std::string::npos;
      },
      kGuard))
      << body;
  const auto res = get("/metrics", "");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type").rfind("text/plain; version=0.0.4", 0), 0U);
  // Text format: comments, or `name{labels} value`.
  const std::regex sample(R"re(([a-z_]+)(\{(?:[^"}]|"[^"]*")*\})? ([-+0-9.eE]+|NaN|\+Inf|-Inf))re");
  std::map<std::string, double> values;
  std::set<std::string> types;
  std::istringstream lines(res->body);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.empty()) continue;
    if (line.rfind("# TYPE ", 0) == 0) {
      types.insert(line.substr(7, line.find(' ', 7) - 7));
      continue;
    }
    if (line[0] == '#') continue;
    std::smatch m;
    ASSERT_TRUE(std::regex_match(line, m, sample)) << line;
    values[m[1].str() + m[2].str()] = std::stod(m[3].str());
  }
  for (const char* t :
       {"pbd_gateway_http_requests_total", "pbd_gateway_http_request_duration_seconds",
        "pbd_gateway_jobs", "pbd_service_up", "pbd_gateway_upload_bytes_total"}) {
    EXPECT_EQ(types.count(t), 1U) << t;
  }
  EXPECT_EQ(
      values
          [R"(pbd_gateway_http_requests_total{method="GET",route="/v1/models/{id}",status="200"})"],
      5);
  EXPECT_EQ(
      values
          [R"(pbd_gateway_http_requests_total{method="GET",route="/v1/models/{id}",status="404"})"],
      1);
  EXPECT_EQ(
      values[R"(pbd_gateway_http_requests_total{method="GET",route="/v1/models",status="401"})"],
      1);
  EXPECT_EQ(values[R"(pbd_gateway_http_request_duration_seconds_count{route="/v1/models/{id}"})"],
            6);
  EXPECT_EQ(values[R"(pbd_gateway_jobs{state="succeeded"})"], 1);
  EXPECT_EQ(values[R"(pbd_gateway_jobs{state="failed"})"], 1);
  EXPECT_EQ(values[R"(pbd_gateway_jobs{state="playing"})"], 0);
  EXPECT_EQ(values.count(R"(pbd_service_up{service="gateway"})"), 1U);
  EXPECT_EQ(values[R"(pbd_service_up{service="motion"})"], 0)
      << "motion is not running in this test";
}

// ---- pbdctl against the real gateway ---------------------------------------

struct CtlRun {
  int code;
  std::string out;
  std::string err;
};

class PbdctlTest : public GatewayTest {
 protected:
  CtlRun ctl(std::vector<std::string> args, const std::string& token = kBothToken) {
    std::vector<std::string> argv = {std::string(PBD_BIN_DIR) + "/pbdctl", "--gateway",
                                     "http://127.0.0.1:" + std::to_string(port_)};
    argv.insert(argv.end(), args.begin(), args.end());
    Process p("pbdctl-" + std::to_string(++runs_), argv, {{"PBD_TOKEN", token}}, log_dir());
    const auto code = p.wait(kGuard);
    return {code.value_or(-1), p.out(), p.err()};
  }
  int runs_ = 0;
};

TEST_F(PbdctlTest, ModelsListShowAndErrors) {
  CtlRun r = ctl({"models", "list", "--action", "pour"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("model-0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("model-5"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("model-1 "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("2 models"), std::string::npos) << r.out;
  r = ctl({"--json", "models", "list", "--all-versions"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out).at("models").size(), 9U);
  r = ctl({"models", "show", "model-3", "--version", "1"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("model     model-3 version 1"), std::string::npos) << r.out;
  // sample_model(3) step 0: a precision grasp ((3 + 0) % 3 == 0) by the left hand (odd n) of
  // "orange".
  EXPECT_NE(r.out.find("precision_grasp  left   orange"), std::string::npos) << r.out;
  r = ctl({"--json", "models", "show", "model-3"});
  EXPECT_EQ(json::parse(r.out).at("version"), 2);
  r = ctl({"models", "versions", "model-3"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 3) << r.out;

  r = ctl({"models", "show", "no-such-model"});
  EXPECT_EQ(r.code, 5);
  EXPECT_NE(r.err.find("HTTP 404 not_found"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("(field id)"), std::string::npos) << r.err;
  r = ctl({"models", "list", "--hand", "third"});
  EXPECT_EQ(r.code, 5);
  EXPECT_NE(r.err.find("(field hand)"), std::string::npos) << r.err;
  r = ctl({"models", "list"}, "");
  EXPECT_EQ(r.code, 4);
  EXPECT_NE(r.err.find("--token"), std::string::npos) << r.err;
  r = ctl({"models", "list"}, kSubmitToken);
  EXPECT_EQ(r.code, 4);
  EXPECT_NE(r.err.find("403"), std::string::npos) << r.err;
  r = ctl({"models", "frobnicate"});
  EXPECT_EQ(r.code, 3);
}

TEST_F(PbdctlTest, TaskRunAndPlanShow) {
  // Shaped like pbd-motion's plans (api/schemas/plan.schema.json), in part.
  std::string reply_json =
      json{{"complete", true},
           {"binding", {{{"model_object", "obj0"}, {"label", "cup"}, {"scene_object", "cup-1"}}}},
           {"fallbacks", {"used the other arm"}},
           {"execution", {{"goal_reached", true}, {"goals", json::array()}}}}
          .dump();
  PlanTaskPeer motion(
      participant_, common::kPlanTaskService,
      [&](const pbd_msgs_srv_dds__PlanTask_Request_&, pbd_msgs_srv_dds__PlanTask_Response_& rp) {
        rp.message = const_cast<char*>("");
        rp.field = const_cast<char*>("");
        rp.plan_json = const_cast<char*>(reply_json.c_str());
      });
  CtlRun r = ctl({"--json", "task", "run", "--model", "model-3", "--scene", "current"});
  ASSERT_EQ(r.code, 0) << r.err;
  const json plan = json::parse(r.out);
  EXPECT_EQ(plan.at("state"), "planned");
  r = ctl({"plan", "show", plan.at("id").get<std::string>()});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("state     planned"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("used the other arm"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("obj0 (cup) -> cup-1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("execution: goal reached"), std::string::npos) << r.out;
  // A scene file and an inline model file.
  std::ofstream(dir_ / "scene.json") << json{{"objects", json::array()}}.dump();
  std::ofstream(dir_ / "model.json") << api::to_json(sample_model(12)).dump();
  r = ctl({"task", "run", "--model-file", (dir_ / "model.json").string(), "--scene",
           (dir_ / "scene.json").string()});
  EXPECT_EQ(r.code, 0) << r.err;
  r = ctl({"task", "run", "--model", "model-3", "--scene", (dir_ / "missing.json").string()});
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("missing.json"), std::string::npos) << r.err;
}

TEST_F(PbdctlTest, SubmitFollowsTheJobToTheEnd) {
  StatePublisher pub(participant_);
  std::mutex mu;
  std::vector<std::thread> workers;
  // Learning's DDS side: accept, then report progress and success.
  StartJobPeer learning(
      participant_, common::kStartJobService,
      [&](const pbd_msgs_srv_dds__StartJob_Request_& rq, pbd_msgs_srv_dds__StartJob_Response_& rp) {
        const std::string id = common::str(rq.job_id);
        std::lock_guard lock(mu);
        workers.emplace_back([&pub, id] {
          std::this_thread::sleep_for(300ms);
          pub.job(id, "playing", 0.3, "playing the bundle");
          std::this_thread::sleep_for(300ms);
          pub.job(id, "succeeded", 1.0, "stored", "model-pour", 1);
        });
        rp.message = const_cast<char*>("");
        rp.field = const_cast<char*>("");
      });
  CtlRun r = ctl({"submit", test_bundle().dir.string()}, kBothToken);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("accepted; following its progress"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("100% succeeded"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("model     model-pour version 1"), std::string::npos) << r.out;
  r = ctl({"--json", "submit", "--no-wait", test_bundle().tar.string()}, kBothToken);
  EXPECT_EQ(r.code, 0) << r.err;
  const json job = json::parse(r.out);
  EXPECT_EQ(job.at("state"), "queued");
  r = ctl({"jobs", "show", job.at("id").get<std::string>()});
  EXPECT_EQ(r.code, 0) << r.err;
  r = ctl({"submit", (dir_ / "no-such-bundle").string()});
  EXPECT_EQ(r.code, 3);
  std::lock_guard lock(mu);
  for (auto& w : workers) w.join();
}

}  // namespace
}  // namespace pbd::test
