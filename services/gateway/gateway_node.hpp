#pragma once

// pbd-gateway's DDS side: the health of every service (heartbeats on
// rt/pbd/health), the latest status of each job (rt/pbd/jobs), each plan
// (rt/pbd/motion/plans) and the current scene (rt/pbd/perception/scene) on
// the boards the HTTP layer (http_api.hpp) reads, and the calls of
// pbd/learning/start_job and pbd/motion/plan_task it makes for it.

#include <memory>

#include "http_api.hpp"
#include "pbd/common/service.hpp"

namespace pbd::gateway {

/// The gateway on the participant of `ctx`: subscribes, starts the HTTP
/// server and stops it on drain. Constructed inside common::run_service();
/// throws common::StartupError for a bad token file, a store that cannot be
/// opened or an address it cannot bind. Must outlive run_service(): the
/// service's waitset refers to its readers' conditions.
class GatewayNode {
 public:
  explicit GatewayNode(common::ServiceContext& ctx);
  ~GatewayNode();
  GatewayNode(const GatewayNode&) = delete;
  GatewayNode& operator=(const GatewayNode&) = delete;

 private:
  struct State;
  void subscribe_health(common::ServiceContext& ctx);
  void subscribe_jobs(common::ServiceContext& ctx);
  void subscribe_plans(common::ServiceContext& ctx);
  void subscribe_scene(common::ServiceContext& ctx);
  /// The functions and boards the HTTP layer calls and reads.
  Backends backends();
  std::unique_ptr<State> st_;
};

}  // namespace pbd::gateway
