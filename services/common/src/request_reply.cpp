#include "pbd/common/request_reply.hpp"

#include <random>

namespace pbd::common::dds {

ServiceTopicNames service_topic_names(std::string_view service) {
  const std::string s(service);
  return {"rq/" + s + "Request", "rr/" + s + "Reply"};
}

std::uint64_t random_client_id() {
  std::random_device rd;
  std::uint64_t id = 0;
  while (id == 0) id = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
  return id;
}

}  // namespace pbd::common::dds
