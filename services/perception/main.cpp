// pbd-perception: frame ring buffer per session, the detailed analysis at
// attention points (depth, table removal, hue/shape/CCH histograms,
// recognition -> ObjectReport), and the current scene with the table's
// octomap (SceneState). The work lives in perception_node.hpp; the
// framework gives it config, logging, DDS, heartbeat and ping.

#include <memory>

#include "pbd/common/service.hpp"
#include "perception_node.hpp"

int main(int argc, char** argv) {
  std::unique_ptr<pbd::perception_service::PerceptionNode> node;
  const int code =
      pbd::common::run_service(argc, argv, "perception", [&node](pbd::common::ServiceContext& ctx) {
        node = std::make_unique<pbd::perception_service::PerceptionNode>(ctx);
        ctx.on_drain([&node] { node->stop(); });
      });
  node.reset();
  return code;
}
