// Integration: GET /v1/models, /v1/models/{id} and its versions: filters, paging,
// versions stored or deleted by another process, on SQLite and on a real
// PostgreSQL.
// The fixture and how the gateway is tested alone: gateway_fixture.hpp.

#include "gateway_fixture.hpp"

#include <pqxx/pqxx>

#include "postgres_server.hpp"

namespace pbd::test {
namespace {

// Long (about 85 lines) on purpose: one walk through the model routes on one
// gateway and one store (filters, paging, one model, its versions, then
// writes by another process against what the gateway already served); the
// later steps check what the earlier ones left cached, so it stays one test.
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

}  // namespace
}  // namespace pbd::test
