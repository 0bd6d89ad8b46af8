// pbd-motion's service (motion_service.hpp says what it answers and how it
// queues); the request reading, the worker and the replies.

#include "motion_service.hpp"

#include <condition_variable>
#include <deque>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>

#include "pbd/api/error.hpp"
#include "pbd/api/json_reader.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/api/objects.hpp"
#include "pbd/api/scene.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"
#include "pbd/common/service.hpp"
#include "pbd/planning/tasks/plan_request.hpp"
#include "pbd/store/model_store.hpp"

namespace pbd::motion_service::detail {

using common::dds::Qos;
using nlohmann::json;
using Request = pbd_msgs_srv_dds__PlanTask_Request_;
using Response = pbd_msgs_srv_dds__PlanTask_Response_;

// The data folder: $PBD_DATA_DIR, else the one the object catalogue's
// default path lies in (the source tree's data/).
std::filesystem::path data_dir() {
  return std::filesystem::path(api::default_object_catalog_path()).parent_path().parent_path();
}
std::string or_default(const std::string& configured, const std::filesystem::path& fallback) {
  return configured.empty() ? fallback.string() : configured;
}

struct Job {
  pbd_msgs_msg_dds__RequestHeader_ header{};
  std::string plan_id;
  std::string request_json;
  dds_instance_handle_t sender = 0;  ///< the request's writer (sample info): ReplyReaders::await
};

struct Reply {
  int status = 0;  // 0 ok, 1 bad request, 2 internal
  std::string message, field, plan_json;
};
Reply bad(std::string field, std::string message) {
  return {1, std::move(message), std::move(field), ""};
}

class MotionNode {
 public:
  explicit MotionNode(common::ServiceContext& ctx)
      : ctx_(ctx),
        names_(common::dds::service_topic_names(common::kPlanTaskService)),
        req_topic_(ctx.participant(), names_.request),
        rep_topic_(ctx.participant(), names_.reply),
        req_reader_(ctx.participant(), req_topic_, Qos::command()),
        rep_writer_(ctx.participant(), rep_topic_, Qos::command()),
        req_cond_(req_reader_),
        plan_topic_(ctx.participant(), common::kPlanTopic),
        plan_writer_(ctx.participant(), plan_topic_, Qos::state()),
        scene_topic_(ctx.participant(), common::kSceneTopic),
        scene_reader_(ctx.participant(), scene_topic_, Qos::state()),
        scene_cond_(scene_reader_) {
    const auto& c = ctx.config();
    try {
      robot_.emplace(planning::RobotModel::load(
          or_default(c.get_string("motion.robot_urdf"), data_dir() / "robot/pbd_dual_pa10.urdf"),
          or_default(c.get_string("motion.robot_srdf"), data_dir() / "robot/pbd_dual_pa10.srdf")));
      catalog_ = api::load_object_catalog(
          or_default(c.get_string("motion.objects_file"), data_dir() / "objects/objects.json"));
    } catch (const api::InputError& e) {
      throw common::StartupError(std::string("cannot load the robot or the object catalogue: ") +
                                 e.what());
    }
    const auto planners = planning::MotionPlanner::planner_names();
    const std::string planner = c.get_string("motion.planner");
    if (std::find(planners.begin(), planners.end(), planner) == planners.end())
      throw common::StartupError("motion.planner = '" + planner + "' is not a planner pbd knows");
    setup_.robot = &*robot_;
    setup_.catalog = &catalog_;
    Eigen::Isometry3d table = Eigen::Isometry3d::Identity();
    table.linear() = Eigen::AngleAxisd(c.get_double("motion.table_yaw"), Eigen::Vector3d::UnitZ())
                         .toRotationMatrix();
    table.translation() =
        Eigen::Vector3d(c.get_double("motion.table_x"), c.get_double("motion.table_y"),
                        c.get_double("motion.table_height"));
    setup_.table.pose = table;
    try {
      setup_.start =
          robot_->named_state(c.get_string("motion.start_state"), robot_->default_state());
    } catch (const api::InputError& e) {
      throw common::StartupError(std::string("motion.start_state: ") + e.what());
    }
    setup_.planner.grasp.planner.planner = planner;
    setup_.planner.grasp.planner.time_budget = c.get_double("motion.time_budget_s");
    setup_.json.max_points = static_cast<int>(c.get_int("motion.max_points"));
    setup_.goal_tolerance = c.get_double("motion.goal_tolerance_m");
    queue_limit_ = static_cast<std::size_t>(c.get_int("motion.queue_limit"));
    store_url_ = c.get_string("store.url");
    // A store that cannot be opened stops the service at start with one line
    // (a container exits and says why), not at its first stored-model request.
    try {
      store_ = store::open_store(store_url_);
    } catch (const std::exception& e) {
      throw common::StartupError(std::string("cannot open the model store (store.url): ") +
                                 e.what());
    }

    // The count is atomic: no reply_mu_, which a reply holds while it
    // waits for discovery (up to 5 s) and the heartbeat must not wait on.
    ctx.watch_count("plan_task replies written before the requester's reader was matched",
                    [this] { return readers_.unmatched_replies(); });
    ctx.on_condition(req_cond_, [this] { take_requests(); });
    ctx.on_condition(scene_cond_, [this] { take_scenes(); });
    ctx.on_drain([this] { stop(); });
    worker_ = std::thread([this] { work(); });
    ctx.log().info("plan_task ready: robot {}, planner {}, {} s a motion, queue limit {}, store {}",
                   robot_->name(), planner, setup_.planner.grasp.planner.time_budget, queue_limit_,
                   store_url_);
  }
  MotionNode(const MotionNode&) = delete;
  MotionNode& operator=(const MotionNode&) = delete;
  ~MotionNode() { stop(); }

 private:
  // Service thread: queue what came, answer "busy" beyond the limit.
  void take_requests() {
    while (req_reader_.take_each([&](const Request& r, const dds_sample_info_t& info) {
      if (!info.valid_data) return;
      Job j{r.header, common::str(r.plan_id), common::str(r.request_json), info.publication_handle};
      std::unique_lock lock(mu_);
      if (stopping_) {
        lock.unlock();
        reply(j, {2, "motion is stopping", "", ""});
      } else if (queue_.size() >= queue_limit_) {
        lock.unlock();
        ctx_.log().warn("plan {}: busy, {} requests queued", j.plan_id, queue_limit_);
        reply(j, {2,
                  "motion is busy: " + std::to_string(queue_limit_) +
                      " plan requests are waiting (motion.queue_limit)",
                  "", ""});
      } else {
        queue_.push_back(std::move(j));
        cv_.notify_one();
      }
    }) == common::dds::Reader<Request>::kMaxBatch) {
    }
  }

  void take_scenes() {
    while (scene_reader_.take_each([&](const pbd_msgs_msg_dds__SceneState_& s,
                                       const dds_sample_info_t& info) {
      if (!info.valid_data) return;
      try {
        auto scene = api::scene_from_json(api::parse_json(common::str(s.scene_json)), "scene");
        std::lock_guard lock(mu_);
        current_ = std::move(scene);
        current_revision_ = s.revision;
      } catch (const std::exception& e) {
        ctx_.log().warn("ignoring a current scene (revision {}) that does not parse: {}",
                        s.revision, e.what());
      }
    }) == common::dds::Reader<pbd_msgs_msg_dds__SceneState_>::kMaxBatch) {
    }
  }

  void stop() {
    std::deque<Job> left;
    {
      std::lock_guard lock(mu_);
      if (stopping_) return;
      stopping_ = true;
      left.swap(queue_);
      cv_.notify_all();
    }
    for (const auto& j : left) reply(j, {2, "motion is stopping", "", ""});
    if (worker_.joinable()) worker_.join();  // the plan in progress ends within its budgets
  }

  void work() {
    planning::MotionPlanner planner(*robot_);
    for (;;) {
      Job job;
      {
        std::unique_lock lock(mu_);
        cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
        if (stopping_) return;
        job = std::move(queue_.front());
        queue_.pop_front();
      }
      Reply r;
      try {
        r = handle(planner, job);
      } catch (const std::exception& e) {
        r = {2, std::string("internal error: ") + e.what(), "", ""};
      }
      if (r.status == 0) {
        ctx_.log().info("plan {}: {}", job.plan_id, r.message);
      } else {
        ctx_.log().warn("plan {}: status {}: {}{}", job.plan_id, r.status,
                        r.field.empty() ? "" : r.field + ": ", r.message);
      }
      try {
        reply(job, r);
        if (r.status == 0) {
          pbd_msgs_msg_dds__PlanState_ state{};
          state.plan_id = const_cast<char*>(job.plan_id.c_str());
          state.plan_json = const_cast<char*>(r.plan_json.c_str());
          plan_writer_.write(state);
        }
      } catch (const std::exception& e) {
        ctx_.log().error("plan {}: cannot write the reply: {}", job.plan_id, e.what());
      }
    }
  }

  // Service thread (busy, stopping) and worker thread. As the common
  // Replier does, a reply waits (up to ReplyReaders::kMatchTimeout) for the
  // requester's reply reader to be matched: each side discovers the other
  // on its own, and a volatile reply written before the match is lost (a
  // fresh requester's fast "bad request" waited out its deadline).
  void reply(const Job& j, const Reply& r) {
    std::lock_guard lock(reply_mu_);
    (void)readers_.await(rep_writer_.handle(), req_reader_.handle(), j.sender, j.header.client_id);
    Response rep{};
    rep.header = j.header;
    rep.status = r.status;
    rep.message = const_cast<char*>(r.message.c_str());
    rep.field = const_cast<char*>(r.field.c_str());
    rep.plan_json = const_cast<char*>(r.plan_json.c_str());
    rep_writer_.write(rep);
  }

  store::ModelStore& store() {
    if (!store_) store_ = store::open_store(store_url_);
    return *store_;
  }

  // Worker thread: the request's model, carried ("model") or stored
  // ("model_id", "version"?). Bad input throws InputError naming the field;
  // other refusals are the reply returned.
  std::optional<Reply> read_model(const api::JsonReader& req, api::TaskModel& task) {
    if (const auto model = req.find("model")) {
      if (req.has("model_id")) return bad("model_id", "give either model_id or model, not both");
      try {
        task = api::task_model_from_json(model->raw());
      } catch (const api::InputError& e) {
        throw e.prefixed(model->path());
      }
      return std::nullopt;
    }
    if (!req.has("model_id")) {
      return bad("model_id",
                 "a plan request needs model_id (a stored model) or model (a task model)");
    }
    const std::string id = req.at("model_id").non_empty_string();
    const auto version = req.get_or("version", std::optional<int>(), [](const api::JsonReader& v) {
      return std::optional<int>(v.integer(1, std::numeric_limits<int>::max()));
    });
    std::optional<api::Result<api::TaskModel, store::StoreError>> got;
    try {
      got.emplace(store().get(id, version));
    } catch (const store::StoreFailure& e) {
      store_.reset();  // reopen next time
      return Reply{2, std::string("the model store is unavailable: ") + e.what(), "", ""};
    }
    if (!*got) return bad(version ? "version" : "model_id", got->error().message);
    task = std::move(got->value());
    return std::nullopt;
  }

  // Worker thread: the request's scene, "current" (perception's latest) or
  // a scene description; `source` says which, for the plan document.
  std::optional<Reply> read_scene(const api::JsonReader& req, api::SceneDescription& scene,
                                  std::string& source) {
    const auto s = req.find("scene");
    if (!s) return bad("scene", "a plan request needs a scene: \"current\" or a scene description");
    if (!s->raw().is_string()) {
      scene = api::scene_from_json(s->raw(), s->path());
      return std::nullopt;
    }
    if (s->string() != "current")
      return bad("scene", "the only scene name is \"current\"; else give a scene description");
    std::lock_guard lock(mu_);
    if (!current_) return bad("scene", "no current scene: perception has published none");
    scene = *current_;
    source = "current (revision " + std::to_string(current_revision_) + ")";
    return std::nullopt;
  }

  // Worker thread: one request, whole. Bad input is status 1 naming the field.
  Reply handle(planning::MotionPlanner& planner, const Job& job) {
    if (job.plan_id.empty()) return bad("plan_id", "a plan request needs a plan_id");
    api::TaskModel task;
    api::SceneDescription scene;
    std::string source = "request";
    try {
      const json req = api::parse_json(job.request_json, "request_json");
      const api::JsonReader in(req);
      in.object();
      if (auto refused = read_model(in, task)) return *refused;
      if (auto refused = read_scene(in, scene, source)) return *refused;
    } catch (const api::InputError& e) {
      // The document itself is the request's request_json.
      return bad(e.field() == "(document)" ? "request_json" : e.field(), e.what());
    }
    // Plan, check, write.
    try {
      auto r = planning::plan_request(planner, setup_, task, scene, job.plan_id, source);
      if (!r) return bad(r.error().field, r.error().message);
      const auto& o = r.value();
      std::string msg = std::string(o.complete ? "planned" : "planned in part") + " in " +
                        std::to_string(o.planning_time_s) + " s, " +
                        std::to_string(o.fallbacks.size()) + " attributes dropped, goal " +
                        (o.goal_reached ? "reached" : "not reached");
      return {0, std::move(msg), "", o.plan_json};
    } catch (const api::InputError& e) {
      return bad(e.field(), e.what());
    }
  }

  common::ServiceContext& ctx_;
  common::dds::ServiceTopicNames names_;
  common::dds::Topic<Request> req_topic_;
  common::dds::Topic<Response> rep_topic_;
  common::dds::Reader<Request> req_reader_;
  common::dds::Writer<Response> rep_writer_;
  common::dds::ReadCondition req_cond_;
  std::mutex reply_mu_;                // reply() from two threads
  common::dds::ReplyReaders readers_;  // await() under reply_mu_
  common::dds::Topic<pbd_msgs_msg_dds__PlanState_> plan_topic_;
  common::dds::Writer<pbd_msgs_msg_dds__PlanState_> plan_writer_;
  common::dds::Topic<pbd_msgs_msg_dds__SceneState_> scene_topic_;
  common::dds::Reader<pbd_msgs_msg_dds__SceneState_> scene_reader_;
  common::dds::ReadCondition scene_cond_;

  std::optional<planning::RobotModel> robot_;
  api::ObjectCatalog catalog_;
  planning::MotionSetup setup_;
  std::size_t queue_limit_ = 8;
  std::string store_url_;
  std::unique_ptr<store::ModelStore> store_;  // opened at start, then worker thread only

  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Job> queue_;
  bool stopping_ = false;
  std::optional<api::SceneDescription> current_;
  std::uint64_t current_revision_ = 0;
  std::thread worker_;  // last: started when everything else exists
};

}  // namespace pbd::motion_service::detail

namespace pbd::motion_service {

MotionService::MotionService(common::ServiceContext& ctx)
    : node_(std::make_unique<detail::MotionNode>(ctx)) {}
MotionService::~MotionService() = default;

}  // namespace pbd::motion_service
