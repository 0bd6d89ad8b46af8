// pbd-gateway's DDS side (gateway_node.hpp): subscriptions, requesters and
// the back ends the HTTP layer calls.

#include "gateway_node.hpp"

#include <mutex>

#include "http_api.hpp"
#include "pbd/api/task_model.hpp"
#include "pbd/common/health_table.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"
#include "pbd/store/model_store.hpp"

namespace pbd::gateway {

namespace {

namespace dds = common::dds;
using common::HealthTable;
using common::str;
using nlohmann::json;

/// The services a deployment runs; each is listed even before it is seen.
const std::vector<std::string> kServices = {"devices", "gateway", "learning", "motion",
                                            "perception"};

/// Overall status: "ok" when every service is up and ready, "down" when one
/// is down, "degraded" otherwise (one starting or degraded).
std::string overall(const std::vector<api::ServiceStatus>& all) {
  std::string status = "ok";
  for (const auto& s : all) {
    if (!s.up) return "down";
    if (s.last->state != api::ServiceState::kReady) status = "degraded";
  }
  return status;
}

std::string utc(const builtin_interfaces_msg_dds__Time_& t) {
  const auto tp = std::chrono::system_clock::time_point(
      std::chrono::duration_cast<std::chrono::system_clock::duration>(
          std::chrono::seconds(t.sec) + std::chrono::nanoseconds(t.nanosec)));
  return api::format_utc(tp);
}

/// A JobStatus as the API's Job document (without links).
json job_json(const pbd_msgs_msg_dds__JobStatus_& m) {
  json detail = json::parse(str(m.detail_json), nullptr, false);
  if (detail.is_discarded() || !detail.is_object()) detail = json::object();
  json model = nullptr;
  if (!str(m.model_id).empty()) model = {{"id", str(m.model_id)}, {"version", m.model_version}};
  return {{"id", str(m.job_id)},   {"state", str(m.state)},      {"progress", m.progress},
          {"stage", str(m.stage)}, {"message", str(m.message)},  {"model", model},
          {"detail", detail},      {"updated_at", utc(m.stamp)}, {"learning_alive", true}};
}

/// A typed reader with its read condition.
template <class T>
struct Subscription {
  dds::Topic<T> topic;
  dds::Reader<T> reader;
  dds::ReadCondition cond;
  Subscription(const dds::Participant& p, const char* name, const dds::Qos& qos)
      : topic(p, name), reader(p, topic, qos), cond(reader) {}
};

/// A requester shared by the HTTP threads: one call at a time; a caller
/// waits for its turn within its own timeout.
template <class Req, class Rep>
struct SharedRequester {
  std::timed_mutex mu;
  dds::Requester<Req, Rep> requester;
  SharedRequester(const dds::Participant& p, const char* service) : requester(p, service) {}

  /// Calls with `fill(req)`; `reply(rep)` turns a reply into an outcome.
  template <class Fill, class Reply>
  CallOutcome call(std::chrono::milliseconds timeout, const std::string& service, Fill&& fill,
                   Reply&& reply) {
    const auto start = std::chrono::steady_clock::now();
    std::unique_lock lock(mu, std::defer_lock);
    if (!lock.try_lock_for(timeout)) {
      return {CallOutcome::Kind::kTimeout, "earlier calls of " + service + " still running", "",
              ""};
    }
    const auto left = timeout - std::chrono::duration_cast<std::chrono::milliseconds>(
                                    std::chrono::steady_clock::now() - start);
    // A service that just started may not have matched yet.
    if (!requester.service_matched())
      (void)requester.wait_for_service(std::min(left, std::chrono::milliseconds(2000)));
    Req req{};
    fill(req);
    auto r = requester.call(req, left);
    if (!r) {
      const auto& e = r.error();
      return {e.code == dds::RequestErrorCode::kNoService ? CallOutcome::Kind::kUnavailable
                                                          : CallOutcome::Kind::kTimeout,
              e.message, "", ""};
    }
    return reply(r.value().get());
  }
};

CallOutcome from_status(int status, const char* message, const char* field, std::string body = "") {
  CallOutcome o;
  o.kind = status == 0   ? CallOutcome::Kind::kOk
           : status == 1 ? CallOutcome::Kind::kRejected
                         : CallOutcome::Kind::kInternal;
  o.message = str(message);
  o.field = str(field);
  o.body = std::move(body);
  return o;
}

}  // namespace

struct GatewayNode::State {
  std::mutex mu;
  std::unique_ptr<HealthTable> table;
  std::unique_ptr<Subscription<pbd_msgs_msg_dds__ServiceHealth_>> health;
  std::unique_ptr<Subscription<pbd_msgs_msg_dds__JobStatus_>> jobs;
  std::unique_ptr<Subscription<pbd_msgs_msg_dds__PlanState_>> plans;
  std::unique_ptr<Subscription<pbd_msgs_msg_dds__SceneState_>> scene;
  std::unique_ptr<
      SharedRequester<pbd_msgs_srv_dds__StartJob_Request_, pbd_msgs_srv_dds__StartJob_Response_>>
      start_job;
  std::unique_ptr<
      SharedRequester<pbd_msgs_srv_dds__PlanTask_Request_, pbd_msgs_srv_dds__PlanTask_Response_>>
      plan_task;
  Board job_board;
  Board plan_board;
  Board scene_board{1};
  std::unique_ptr<HttpApi> http;
};

namespace {

/// The token set gateway.auth and gateway.token_file ask for, and what to
/// say of it once the port is bound (so that a start that fails says one line).
struct Auth {
  TokenSet tokens = TokenSet::disabled();
  std::string note;  ///< logged after start()
  bool warn = true;  ///< note is a warning (no or no valid tokens)
};

Auth load_auth(const common::Config& cfg) {
  Auth a;
  const std::string auth = cfg.get_string("gateway.auth");
  const std::string token_file = cfg.get_string("gateway.token_file");
  if (auth == "tokens" && token_file.empty()) {
    // No token can be valid: fail closed, but keep /v1/health and
    // /metrics (public) answering for probes.
    a.tokens = TokenSet::parse("", "(none)");
    a.note =
        "gateway.token_file is empty: every route but /v1/health and /metrics answers 401; "
        "name a token file, or set gateway.auth: off to serve without authentication";
  } else if (auth == "tokens") {
    try {
      a.tokens = TokenSet::from_file(token_file);
    } catch (const api::InputError& e) {
      throw common::StartupError(std::string("bad token file: ") + e.what());
    }
    a.note = std::to_string(a.tokens.size()) + " bearer tokens from " + token_file;
    a.warn = false;
  } else {
    a.note = "gateway.auth is off: every route is served without a token";
  }
  return a;
}

/// The HTTP server's settings (gateway.*, jobs.dir, store.url); a store that
/// cannot be opened is a StartupError.
HttpSettings http_settings(const common::Config& cfg) {
  HttpSettings http;
  http.address = cfg.get_string("gateway.listen_address");
  http.port = static_cast<int>(cfg.get_int("gateway.listen_port"));
  http.body_limit_bytes = static_cast<std::size_t>(cfg.get_int("gateway.body_limit_bytes"));
  http.upload_limit_bytes = static_cast<std::size_t>(cfg.get_int("gateway.upload_limit_bytes"));
  http.threads = static_cast<int>(cfg.get_int("gateway.threads"));
  http.jobs_dir = cfg.get_string("jobs.dir");
  http.store_url = cfg.get_string("store.url");
  // A store that cannot be opened stops the gateway at start with one line
  // (a container exits and says why), not at its first model request.
  try {
    (void)store::open_store(http.store_url);
  } catch (const std::exception& e) {
    throw common::StartupError(std::string("cannot open the model store (store.url): ") + e.what());
  }
  http.start_job_timeout = std::chrono::milliseconds(
      static_cast<long>(cfg.get_double("gateway.start_job_timeout_s") * 1000));
  http.plan_timeout =
      std::chrono::milliseconds(static_cast<long>(cfg.get_double("gateway.plan_timeout_s") * 1000));
  http.job_rate = cfg.get_double("gateway.job_rate");

  return http;
}

}  // namespace

void GatewayNode::subscribe_health(common::ServiceContext& ctx) {
  auto& st = *st_;
  auto& part = ctx.participant();
  st.health = std::make_unique<Subscription<pbd_msgs_msg_dds__ServiceHealth_>>(
      part, common::kHealthTopic, dds::Qos::state());
  ctx.on_condition(st.health->cond, [&st, &ctx] {
    st.health->reader.take_each(
        [&](const pbd_msgs_msg_dds__ServiceHealth_& msg, const dds_sample_info_t& info) {
          std::lock_guard lock(st.mu);
          if (info.valid_data) {
            if (auto h = common::from_msg(msg)) {
              st.table->update(*h, HealthTable::Clock::now());
            } else {
              ctx.log().warn("heartbeat from '{}' with unknown state {}", msg.service, msg.state);
            }
          }
          // Writer disposed (clean stop) or lost liveliness (killed): the key
          // field names the service, on valid and invalid samples alike.
          if (info.instance_state != DDS_IST_ALIVE && msg.service != nullptr)
            st.table->mark_gone(msg.service);
        });
  });
}

void GatewayNode::subscribe_jobs(common::ServiceContext& ctx) {
  auto& st = *st_;
  auto& part = ctx.participant();
  st.jobs = std::make_unique<Subscription<pbd_msgs_msg_dds__JobStatus_>>(part, common::kJobTopic,
                                                                         dds::Qos::state());
  ctx.on_condition(st.jobs->cond, [&st] {
    st.jobs->reader.take_each(
        [&](const pbd_msgs_msg_dds__JobStatus_& msg, const dds_sample_info_t& info) {
          const std::string id = str(msg.job_id);
          if (id.empty()) return;
          if (info.valid_data) st.job_board.put(id, job_json(msg));
          // No writer left (pbd-learning killed, its lease ran out, or it
          // stopped): the key names the job on invalid samples too. A job that
          // is not final shows that nobody runs it until a restarted
          // pbd-learning resumes it from its job record and publishes again.
          if (info.instance_state != DDS_IST_ALIVE) {
            auto cur = st.job_board.get(id);
            if (cur && !is_terminal_job_state(cur->doc.value("state", "")) &&
                cur->doc.value("learning_alive", true)) {
              cur->doc["learning_alive"] = false;
              cur->doc["updated_at"] = api::format_utc(std::chrono::system_clock::now());
              st.job_board.put(id, std::move(cur->doc));
            }
          }
        });
  });
}

void GatewayNode::subscribe_plans(common::ServiceContext& ctx) {
  auto& st = *st_;
  auto& part = ctx.participant();
  st.plans = std::make_unique<Subscription<pbd_msgs_msg_dds__PlanState_>>(part, common::kPlanTopic,
                                                                          dds::Qos::state());
  ctx.on_condition(st.plans->cond, [&st, &ctx] {
    st.plans->reader.take_each(
        [&](const pbd_msgs_msg_dds__PlanState_& msg, const dds_sample_info_t& info) {
          if (!info.valid_data || str(msg.plan_id).empty()) return;
          json plan = json::parse(str(msg.plan_json), nullptr, false);
          if (plan.is_discarded()) {
            ctx.log().warn("plan '{}' on {} is not JSON; ignored", str(msg.plan_id),
                           common::kPlanTopic);
            return;
          }
          const std::string id = str(msg.plan_id);
          json doc = {{"id", id},
                      {"state", "planned"},
                      {"plan", plan},
                      {"error", nullptr},
                      {"updated_at", api::format_utc(std::chrono::system_clock::now())}};
          // Keep the request of a plan this gateway asked for.
          if (auto before = st.plan_board.get(id); before && before->doc.contains("request")) {
            doc["request"] = before->doc.at("request");
          }
          st.plan_board.put(id, doc);
        });
  });
}

void GatewayNode::subscribe_scene(common::ServiceContext& ctx) {
  auto& st = *st_;
  auto& part = ctx.participant();
  st.scene = std::make_unique<Subscription<pbd_msgs_msg_dds__SceneState_>>(
      part, common::kSceneTopic, dds::Qos::state());
  ctx.on_condition(st.scene->cond, [&st, &ctx] {
    st.scene->reader.take_each(
        [&](const pbd_msgs_msg_dds__SceneState_& msg, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          json scene = json::parse(str(msg.scene_json), nullptr, false);
          if (scene.is_discarded()) {
            ctx.log().warn("scene on {} is not JSON; ignored", common::kSceneTopic);
            return;
          }
          st.scene_board.put("current",
                             {{"scene", scene},
                              {"revision", msg.revision},
                              {"received_at", api::format_utc(std::chrono::system_clock::now())}});
        });
  });
}

Backends GatewayNode::backends() {
  auto& st = *st_;
  Backends b;
  b.health = [&st] {
    std::vector<api::ServiceStatus> all;
    {
      std::lock_guard lock(st.mu);
      all = st.table->snapshot(HealthTable::Clock::now());
    }
    json services = json::array();
    for (const auto& s : all) services.push_back(api::to_json(s));
    return json{{"status", overall(all)}, {"services", services}};
  };
  b.start_job = [&st](const StartJobArgs& a, std::chrono::milliseconds timeout) {
    const std::string bundle = a.bundle_path.string();
    const std::string dir = a.job_dir.string();
    return st.start_job->call(
        timeout, common::kStartJobService,
        [&](pbd_msgs_srv_dds__StartJob_Request_& req) {
          req.job_id = const_cast<char*>(a.job_id.c_str());
          req.bundle_path = const_cast<char*>(bundle.c_str());
          req.job_dir = const_cast<char*>(dir.c_str());
          req.rate = a.rate;
        },
        [](const pbd_msgs_srv_dds__StartJob_Response_& rep) {
          return from_status(rep.status, rep.message, rep.field);
        });
  };
  b.plan_task = [&st](const std::string& plan_id, const std::string& request_json,
                      std::chrono::milliseconds timeout) {
    return st.plan_task->call(
        timeout, common::kPlanTaskService,
        [&](pbd_msgs_srv_dds__PlanTask_Request_& req) {
          req.plan_id = const_cast<char*>(plan_id.c_str());
          req.request_json = const_cast<char*>(request_json.c_str());
        },
        [](const pbd_msgs_srv_dds__PlanTask_Response_& rep) {
          return from_status(rep.status, rep.message, rep.field, str(rep.plan_json));
        });
  };
  b.jobs = &st.job_board;
  b.plans = &st.plan_board;
  b.scene = &st.scene_board;

  return b;
}

GatewayNode::GatewayNode(common::ServiceContext& ctx) : st_(std::make_unique<State>()) {
  auto& st = *st_;
  const auto& cfg = ctx.config();
  auto& part = ctx.participant();
  const auto down_after = std::chrono::duration_cast<HealthTable::Clock::duration>(
      std::chrono::duration<double>(cfg.get_double("gateway.down_after_s")));
  st.table = std::make_unique<HealthTable>(kServices, down_after);
  // Authentication first: a bad token file stops the gateway at start.
  Auth auth = load_auth(cfg);
  subscribe_health(ctx);
  subscribe_jobs(ctx);
  subscribe_plans(ctx);
  subscribe_scene(ctx);
  st.start_job = std::make_unique<std::remove_reference_t<decltype(*st.start_job)>>(
      part, common::kStartJobService);
  st.plan_task = std::make_unique<std::remove_reference_t<decltype(*st.plan_task)>>(
      part, common::kPlanTaskService);

  const HttpSettings http = http_settings(cfg);
  Backends b = backends();
  st.http = std::make_unique<HttpApi>(http, std::move(auth.tokens), std::move(b), ctx.log_ptr());
  st.http->start();
  if (auth.warn) {
    ctx.log().warn("{}", auth.note);
  } else {
    ctx.log().info("{}", auth.note);
  }
  ctx.on_drain([&st] {
    st.job_board.close();
    st.http->stop();
  });
}

GatewayNode::~GatewayNode() = default;

}  // namespace pbd::gateway
