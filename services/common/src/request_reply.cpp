#include "pbd/common/request_reply.hpp"

#include <algorithm>
#include <cstring>
#include <random>
#include <thread>

namespace pbd::common::dds {

namespace {

// USER_DATA of a requester's reply reader: a tag and the client id's 8 bytes.
constexpr char kUserDataTag[] = "pbd.client:";
constexpr std::size_t kTagSize = sizeof(kUserDataTag) - 1;
constexpr std::size_t kUserDataSize = kTagSize + sizeof(std::uint64_t);

// The client id in `qos`'s USER_DATA, or 0 when it carries none.
std::uint64_t client_id_of(const dds_qos_t* qos) {
  void* value = nullptr;
  std::size_t size = 0;
  if (qos == nullptr || !dds_qget_userdata(qos, &value, &size)) return 0;
  std::uint64_t id = 0;
  if (size == kUserDataSize && std::memcmp(value, kUserDataTag, kTagSize) == 0) {
    std::memcpy(&id, static_cast<const char*>(value) + kTagSize, sizeof id);
  }
  dds_free(value);
  return id;
}

}  // namespace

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

Qos reply_reader_qos(std::uint64_t client_id) {
  Qos q = Qos::command();
  char data[kUserDataSize];
  std::memcpy(data, kUserDataTag, kTagSize);
  std::memcpy(data + kTagSize, &client_id, sizeof client_id);
  dds_qset_userdata(q.get(), data, sizeof data);
  return q;
}

void ReplyReaders::refresh(dds_entity_t reply_writer) {
  ids_.clear();
  for (;;) {
    handles_.resize(std::max<std::size_t>(handles_.size(), 8));
    const dds_return_t n =
        dds_get_matched_subscriptions(reply_writer, handles_.data(), handles_.size());
    if (n < 0) return;  // the writer is being deleted: nothing matches
    if (static_cast<std::size_t>(n) > handles_.size()) {
      handles_.resize(static_cast<std::size_t>(n));
      continue;
    }
    for (dds_return_t i = 0; i < n; ++i) {
      dds_builtintopic_endpoint_t* ep =
          dds_get_matched_subscription_data(reply_writer, handles_[i]);
      if (ep == nullptr) continue;  // unmatched since
      if (const std::uint64_t id = client_id_of(ep->qos); id != 0) ids_.push_back(id);
      dds_builtintopic_free_endpoint(ep);
    }
    return;
  }
}

bool ReplyReaders::await(dds_entity_t reply_writer, dds_entity_t request_reader,
                         dds_instance_handle_t request_writer, std::uint64_t client_id) {
  const auto known = [&] { return std::find(ids_.begin(), ids_.end(), client_id) != ids_.end(); };
  if (known()) return true;
  const auto deadline = std::chrono::steady_clock::now() + kMatchTimeout;
  for (;;) {
    refresh(reply_writer);
    if (known()) return true;
    // A requester whose request writer is no longer matched went away.
    dds_builtintopic_endpoint_t* sender =
        dds_get_matched_publication_data(request_reader, request_writer);
    if (sender == nullptr || std::chrono::steady_clock::now() >= deadline) {
      if (sender != nullptr) dds_builtintopic_free_endpoint(sender);
      unmatched_.fetch_add(1);
      return false;
    }
    dds_builtintopic_free_endpoint(sender);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

}  // namespace pbd::common::dds
