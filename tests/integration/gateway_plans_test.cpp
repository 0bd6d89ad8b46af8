// Integration: POST /v1/tasks, GET /v1/plans/{id} and GET /v1/scene: tasks planned by
// the test's stand-in for pbd-motion, bad and mutated requests told by
// name, a motion that is down or late; the scene perception published.
// The fixture and how the gateway is tested alone: gateway_fixture.hpp.

#include "gateway_fixture.hpp"
#include "json_mutations.hpp"

namespace pbd::test {
namespace {

// Long (about 110 lines) on purpose: one stand-in motion records every
// request it gets, and the steps are checked against that record in turn
// (a stored and an inline model planned, a dozen bad requests that must not
// reach it, a refusal, a plan it published), so it stays one test.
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
  expect_error(post_json("/v1/tasks", {{"model", "not a model"}, {"scene", "current"}}),
               "/v1/tasks", "post", 400, "bad_model", "model");
  expect_error(
      post_json("/v1/tasks",
                {{"model_id", "model-3"}, {"version", 4294967297LL}, {"scene", "current"}}),
      "/v1/tasks", "post", 400, "bad_request", "version");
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

}  // namespace
}  // namespace pbd::test
