// pbd-gateway: the one network API (HTTP/JSON, api/openapi.yaml,
// docs/gateway.md); gateway_node.hpp is its DDS side, http_api.hpp its HTTP side.

#include <csignal>
#include <memory>

#include "gateway_node.hpp"

int main(int argc, char** argv) {
  // A client that closes its connection while the gateway writes to it is
  // an error on that connection (httplib sees EPIPE), not the end of the
  // gateway: no SIGPIPE.
  std::signal(SIGPIPE, SIG_IGN);
  // Outlives run_service(): the waitset refers to the readers' conditions.
  std::unique_ptr<pbd::gateway::GatewayNode> node;
  const int code =
      pbd::common::run_service(argc, argv, "gateway", [&node](pbd::common::ServiceContext& ctx) {
        node = std::make_unique<pbd::gateway::GatewayNode>(ctx);
      });
  node.reset();
  return code;
}
