// Integration: the gateway as a whole: bearer tokens and scopes, authentication off,
// a bad token file, and the Prometheus metrics.
// The fixture and how the gateway is tested alone: gateway_fixture.hpp.

#include "gateway_fixture.hpp"

namespace pbd::test {
namespace {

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

}  // namespace
}  // namespace pbd::test
