// Integration: pbdctl against the real gateway: models, tasks and plans, a submitted
// bundle followed to its end.
// The fixture and how the gateway is tested alone: gateway_fixture.hpp.

#include "gateway_fixture.hpp"

namespace pbd::test {
namespace {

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
