// Integration: the real pbd-motion process on the test's own DDS domain.
// This test is a DDS peer of it: it stores a model in a SQLite store the
// service opens (store.url), calls pbd/motion/plan_task, reads the plans
// the service publishes and publishes the current scene as perception would.

#include <signal.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <latch>
#include <nlohmann/json.hpp>
#include <thread>

#include "pbd/api/model_json.hpp"
#include "pbd/common/config.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"
#include "pbd/store/model_store.hpp"
#include "pour_model.hpp"
#include "process.hpp"

namespace pbd::test {
namespace {

using namespace std::chrono_literals;
using common::dds::Qos;
using nlohmann::json;
using Request = pbd_msgs_srv_dds__PlanTask_Request_;
using Response = pbd_msgs_srv_dds__PlanTask_Response_;
constexpr auto kGuard = 120s;  // hang guard only: a plan takes seconds

std::uint32_t test_domain() {
  return static_cast<std::uint32_t>(
      common::Config::load(std::nullopt, common::process_env()).get_int("dds.domain"));
}

json new_scene() {
  std::ifstream in(std::string(PBD_DATA_DIR) + "/scenes/pour-new-scene.json");
  return json::parse(in);
}

struct Answer {
  int status = -1;
  std::string message, field;
  json plan;
};

class MotionServiceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(std::filesystem::temp_directory_path() /
                                     ("pbd-motion-it-" + std::to_string(getpid())));
    std::filesystem::create_directories(*dir_);
    model_ = new api::TaskModel(pour_model(1, "pour-demo"));
    auto store = store::open_store("sqlite:" + (*dir_ / "models.db").string());
    ASSERT_TRUE(store->put(*model_));
    const auto logs = std::filesystem::path(PBD_TEST_LOG_DIR);
    motion_ = new Process(
        "motion", {std::string(PBD_BIN_DIR) + "/pbd-motion"},
        {{"PBD_STORE_URL", "sqlite:" + (*dir_ / "models.db").string()}, {"PBD_LOG_FORMAT", "json"}},
        logs);
    participant_ = new common::dds::Participant(test_domain());
    requester_ =
        new common::dds::Requester<Request, Response>(*participant_, common::kPlanTaskService);
    ASSERT_TRUE(requester_->wait_for_service(30s)) << motion_->err();
  }
  static void TearDownTestSuite() {
    delete requester_;
    delete participant_;
    if (motion_ != nullptr) {
      motion_->signal(SIGTERM);
      EXPECT_EQ(motion_->wait(30s), std::optional<int>(0)) << motion_->err();
    }
    delete motion_;
    delete model_;
    std::filesystem::remove_all(*dir_);
    delete dir_;
  }

  static Answer call(const std::string& plan_id, const std::string& request_json) {
    Request req{};
    req.plan_id = const_cast<char*>(plan_id.c_str());
    req.request_json = const_cast<char*>(request_json.c_str());
    auto r = requester_->call(req, kGuard);
    EXPECT_TRUE(r) << (r ? "" : r.error().message);
    Answer a;
    if (!r) return a;
    a.status = r.value()->status;
    a.message = common::str(r.value()->message);
    a.field = common::str(r.value()->field);
    const std::string plan = common::str(r.value()->plan_json);
    if (!plan.empty()) a.plan = json::parse(plan);
    return a;
  }
  static Answer call(const std::string& plan_id, const json& request) {
    return call(plan_id, request.dump());
  }

  static std::filesystem::path* dir_;
  static api::TaskModel* model_;
  static Process* motion_;
  static common::dds::Participant* participant_;
  static common::dds::Requester<Request, Response>* requester_;
};
std::filesystem::path* MotionServiceTest::dir_ = nullptr;
api::TaskModel* MotionServiceTest::model_ = nullptr;
Process* MotionServiceTest::motion_ = nullptr;
common::dds::Participant* MotionServiceTest::participant_ = nullptr;
common::dds::Requester<Request, Response>* MotionServiceTest::requester_ = nullptr;

// The hand each action used, and whether an action dropped its Hand.
std::string hand_used(const json& plan, std::size_t action) {
  return plan.at("actions").at(action).at("hand_used").get<std::string>();
}
bool dropped(const json& plan, std::size_t action, const std::string& attribute) {
  for (const auto& d : plan.at("actions").at(action).at("dropped"))
    if (d.at("attribute") == attribute) return true;
  return false;
}

TEST_F(MotionServiceTest, StoredModelInANewSceneTakesTheOtherArms) {
  // Plans are published too (transient-local: a reader that comes later gets them).
  common::dds::Topic<pbd_msgs_msg_dds__PlanState_> topic(*participant_, common::kPlanTopic);
  common::dds::Reader<pbd_msgs_msg_dds__PlanState_> plans(*participant_, topic, Qos::state());
  const Answer a =
      call("plan-stored", json{{"model_id", "pour-demo"}, {"version", 1}, {"scene", new_scene()}});
  ASSERT_EQ(a.status, 0) << a.field << ": " << a.message;
  EXPECT_EQ(a.plan.at("plan_id"), "plan-stored");
  EXPECT_EQ(a.plan.at("model").at("id"), "pour-demo");
  EXPECT_EQ(a.plan.at("model").at("version"), 1);
  EXPECT_TRUE(a.plan.at("complete").get<bool>()) << a.plan.at("fallbacks").dump(1);
  // The fallback of the demo: the cup out of the left hand's reach is taken
  // by the right, so the left arm pours.
  EXPECT_EQ(hand_used(a.plan, 0), "right");
  EXPECT_TRUE(dropped(a.plan, 0, "hand"));
  EXPECT_EQ(hand_used(a.plan, 1), "left");
  EXPECT_TRUE(dropped(a.plan, 1, "hand"));
  EXPECT_TRUE(a.plan.at("execution").at("goal_reached").get<bool>());
  std::optional<json> published;
  ASSERT_TRUE(eventually(
      [&] {
        plans.take_each([&](const pbd_msgs_msg_dds__PlanState_& s, const dds_sample_info_t& info) {
          if (info.valid_data && common::str(s.plan_id) == "plan-stored")
            published = json::parse(common::str(s.plan_json));
        });
        return published.has_value();
      },
      30s));
  EXPECT_EQ(*published, a.plan);
}

TEST_F(MotionServiceTest, InlineModel) {
  const Answer a =
      call("plan-inline", json{{"model", api::to_json(*model_)}, {"scene", new_scene()}});
  ASSERT_EQ(a.status, 0) << a.field << ": " << a.message;
  EXPECT_EQ(a.plan.at("model").at("version"), 0);
  EXPECT_EQ(a.plan.at("scene_source"), "request");
  EXPECT_EQ(a.plan.at("actions").size(), model_->actions.size());
}

TEST_F(MotionServiceTest, BadRequestsNameTheFieldAndTheServiceKeepsAnswering) {
  json model = api::to_json(*model_);
  model["actions"][0]["hand"]["value"] = "middle";
  Answer a = call("bad-model", json{{"model", model}, {"scene", new_scene()}});
  EXPECT_EQ(a.status, 1);
  EXPECT_EQ(a.field, "model.actions[0].hand.value") << a.message;
  EXPECT_TRUE(a.plan.is_null());

  a = call("bad-json", std::string("{\"model_id\": "));
  EXPECT_EQ(a.status, 1);
  EXPECT_EQ(a.field, "request_json");

  a = call("unknown-model", json{{"model_id", "no-such-model"}, {"scene", new_scene()}});
  EXPECT_EQ(a.status, 1);
  EXPECT_EQ(a.field, "model_id");

  a = call("bad-version", json{{"model_id", "pour-demo"}, {"version", 0}, {"scene", new_scene()}});
  EXPECT_EQ(a.status, 1);
  EXPECT_EQ(a.field, "version");

  a = call("no-scene", json{{"model_id", "pour-demo"}});
  EXPECT_EQ(a.status, 1);
  EXPECT_EQ(a.field, "scene");

  json scene = new_scene();
  scene["objects"][0]["label"] = "teapot";
  a = call("bad-label", json{{"model_id", "pour-demo"}, {"scene", scene}});
  EXPECT_EQ(a.status, 1);
  EXPECT_EQ(a.field, "scene.objects[0].label") << a.message;

  a = call("", json{{"model_id", "pour-demo"}, {"scene", new_scene()}});
  EXPECT_EQ(a.status, 1);
  EXPECT_EQ(a.field, "plan_id");

  // A scene without the model's bottle.
  scene = new_scene();
  json kept = json::array();
  for (const auto& o : scene.at("objects"))
    if (o.at("label") != "bottle") kept.push_back(o);
  scene["objects"] = kept;
  a = call("no-bottle", json{{"model_id", "pour-demo"}, {"scene", scene}});
  EXPECT_EQ(a.status, 1);
  EXPECT_EQ(a.field, "scene.objects");
  EXPECT_EQ(a.message, "the task needs a 'bottle' (obj1) and the scene has none");

  // Still there, still planning.
  EXPECT_FALSE(motion_->wait(0ms).has_value()) << motion_->err();
  a = call("after-bad", json{{"model_id", "pour-demo"}, {"scene", new_scene()}});
  EXPECT_EQ(a.status, 0) << a.field << ": " << a.message;
}

TEST_F(MotionServiceTest, RequestsBeyondTheQueueLimitAreBusyNotLost) {
  // 12 clients at once against one worker and a queue of 8 (the default
  // motion.queue_limit): the first is planned, 8 wait, the rest are told
  // "busy" at once; every client gets an answer.
  constexpr int kClients = 12;
  api::TaskModel grasp_only;
  grasp_only.id = "grasp-only";
  grasp_only.objects = {model_->objects.at(1)};  // the bottle
  grasp_only.actions = {model_->actions.at(1)};
  grasp_only.actions[0].action_symbol.value = api::ActionSymbol::kPowerGrasp;
  grasp_only.actions[0].target_object.reset();
  grasp_only.provenance = model_->provenance;
  const std::string request =
      json{{"model", api::to_json(grasp_only)}, {"scene", new_scene()}}.dump();
  std::vector<std::unique_ptr<common::dds::Requester<Request, Response>>> clients;
  for (int i = 0; i < kClients; ++i) {
    clients.push_back(std::make_unique<common::dds::Requester<Request, Response>>(
        *participant_, common::kPlanTaskService));
    ASSERT_TRUE(clients.back()->wait_for_service(30s));
  }
  std::vector<int> status(kClients, -1);
  std::vector<std::string> message(kClients);
  std::latch go(kClients);
  std::vector<std::thread> threads;
  for (int i = 0; i < kClients; ++i)
    threads.emplace_back([&, i] {
      const std::string id = "queued-" + std::to_string(i);
      Request req{};
      req.plan_id = const_cast<char*>(id.c_str());
      req.request_json = const_cast<char*>(request.c_str());
      go.arrive_and_wait();
      auto r = clients[static_cast<std::size_t>(i)]->call(req, kGuard);
      if (r) {
        status[static_cast<std::size_t>(i)] = r.value()->status;
        message[static_cast<std::size_t>(i)] = common::str(r.value()->message);
      }
    });
  for (auto& t : threads) t.join();
  int ok = 0, busy = 0;
  for (int i = 0; i < kClients; ++i) {
    ok += status[static_cast<std::size_t>(i)] == 0;
    if (status[static_cast<std::size_t>(i)] == 2) {
      ++busy;
      EXPECT_NE(message[static_cast<std::size_t>(i)].find("busy"), std::string::npos)
          << message[static_cast<std::size_t>(i)];
    }
  }
  EXPECT_EQ(ok + busy, kClients) << "every client answered, planned or busy";
  // How many are busy depends on how fast the worker plans while the
  // requests arrive (a timing matter, not asserted: on an idle machine the
  // first plans finish before the last requests come).
  EXPECT_GE(ok, 1);
}

TEST_F(MotionServiceTest, CurrentSceneFromPerception) {
  // Nothing published yet (no other test publishes a scene): "current" is
  // refused first.
  common::dds::Topic<pbd_msgs_msg_dds__SceneState_> topic(*participant_, common::kSceneTopic);
  {
    const Answer none = call("current-none", json{{"model_id", "pour-demo"}, {"scene", "current"}});
    EXPECT_EQ(none.status, 1);
    EXPECT_EQ(none.field, "scene");
    EXPECT_NE(none.message.find("no current scene"), std::string::npos) << none.message;
  }
  common::dds::Writer<pbd_msgs_msg_dds__SceneState_> writer(*participant_, topic, Qos::state());
  json scene = new_scene();
  scene["revision"] = 7;
  const std::string text = scene.dump();
  pbd_msgs_msg_dds__SceneState_ msg{};
  msg.scene_json = const_cast<char*>(text.c_str());
  msg.revision = 7;
  writer.write(msg);
  // The service reads it on its own thread: ask until it has it.
  Answer a;
  ASSERT_TRUE(eventually(
      [&] {
        a = call("current", json{{"model_id", "pour-demo"}, {"scene", "current"}});
        return a.status != 1 || a.message.find("no current scene") == std::string::npos;
      },
      kGuard));
  ASSERT_EQ(a.status, 0) << a.field << ": " << a.message;
  EXPECT_EQ(a.plan.at("scene_source"), "current (revision 7)");
  EXPECT_EQ(hand_used(a.plan, 0), "right");
}

}  // namespace
}  // namespace pbd::test
