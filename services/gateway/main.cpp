// pbd-gateway: the one network API (HTTP/JSON, api/openapi.yaml). Today it
// serves the health of every service, read from their heartbeats on
// rt/pbd/health.

#include <mutex>

#include "http_api.hpp"
#include "pbd/common/health_table.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/service.hpp"

namespace {

using pbd::common::HealthTable;

/// The services a deployment runs; each is listed even before it is seen.
const std::vector<std::string> kServices = {"devices", "gateway", "learning", "motion", "perception"};

/// Overall status: "ok" when every service is up and ready, "down" when one
/// is down, "degraded" otherwise (one starting or degraded).
std::string overall(const std::vector<pbd::api::ServiceStatus>& all) {
  std::string status = "ok";
  for (const auto& s : all) {
    if (!s.up) return "down";
    if (s.last->state != pbd::api::ServiceState::kReady) status = "degraded";
  }
  return status;
}

}  // namespace

int main(int argc, char** argv) {
  // Outlive run_service(): the waitset refers to the reader's condition.
  struct State {
    std::mutex mu;
    std::unique_ptr<HealthTable> table;
    std::unique_ptr<pbd::common::dds::Topic<pbd_msgs_msg_dds__ServiceHealth_>> topic;
    std::unique_ptr<pbd::common::dds::Reader<pbd_msgs_msg_dds__ServiceHealth_>> reader;
    std::unique_ptr<pbd::common::dds::ReadCondition> cond;
    std::unique_ptr<pbd::gateway::HttpApi> http;
  } st;

  return pbd::common::run_service(argc, argv, "gateway", [&st](pbd::common::ServiceContext& ctx) {
    namespace dds = pbd::common::dds;
    const auto& cfg = ctx.config();
    const auto down_after = std::chrono::duration_cast<HealthTable::Clock::duration>(
        std::chrono::duration<double>(cfg.get_double("gateway.down_after_s")));
    st.table = std::make_unique<HealthTable>(kServices, down_after);
    st.topic = std::make_unique<dds::Topic<pbd_msgs_msg_dds__ServiceHealth_>>(
        ctx.participant(), pbd::common::kHealthTopic);
    st.reader = std::make_unique<dds::Reader<pbd_msgs_msg_dds__ServiceHealth_>>(
        ctx.participant(), *st.topic, dds::Qos::state());
    st.cond = std::make_unique<dds::ReadCondition>(*st.reader);
    ctx.on_condition(*st.cond, [&st, &ctx] {
      st.reader->take_each([&](const pbd_msgs_msg_dds__ServiceHealth_& msg,
                               const dds_sample_info_t& info) {
        std::lock_guard lock(st.mu);
        if (info.valid_data) {
          if (auto h = pbd::common::from_msg(msg)) {
            st.table->update(*h, HealthTable::Clock::now());
          } else {
            ctx.log().warn("heartbeat from '{}' with unknown state {}", msg.service, msg.state);
          }
        }
        // Writer disposed (clean stop) or lost liveliness (killed): the key
        // field names the service, on valid and invalid samples alike.
        if (info.instance_state != DDS_IST_ALIVE && msg.service != nullptr) {
          st.table->mark_gone(msg.service);
        }
      });
    });

    pbd::gateway::HttpSettings http;
    http.address = cfg.get_string("gateway.listen_address");
    http.port = static_cast<int>(cfg.get_int("gateway.listen_port"));
    http.body_limit_bytes = static_cast<std::size_t>(cfg.get_int("gateway.body_limit_bytes"));
    http.threads = static_cast<int>(cfg.get_int("gateway.threads"));
    st.http = std::make_unique<pbd::gateway::HttpApi>(
        http,
        [&st] {
          std::vector<pbd::api::ServiceStatus> all;
          {
            std::lock_guard lock(st.mu);
            all = st.table->snapshot(HealthTable::Clock::now());
          }
          nlohmann::json services = nlohmann::json::array();
          for (const auto& s : all) services.push_back(pbd::api::to_json(s));
          return nlohmann::json{{"status", overall(all)}, {"services", services}};
        },
        ctx.log_ptr());
    st.http->start();
    ctx.on_drain([&st] { st.http->stop(); });
  });
}
