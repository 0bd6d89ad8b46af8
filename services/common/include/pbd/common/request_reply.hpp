#pragma once

// Request/reply over two DDS topics, named as ROS 2 names service topics:
// service "pbd/devices/ping" uses "rq/pbd/devices/pingRequest" and
// "rr/pbd/devices/pingReply". Both message types carry a
// pbd_msgs::msg::RequestHeader (`header` member) with the requester's random
// client id and a per-request sequence number; a requester keeps only the
// reply with its own id and number, so many requesters share one service.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <cstdint>
#include <string>
#include <string_view>

#include "pbd/api/result.hpp"
#include "pbd/common/dds.hpp"

namespace pbd::common::dds {

/// Why a request got no reply.
enum class RequestErrorCode {
  kTimeout,    ///< no matching reply before the deadline
  kNoService,  ///< no replier matched the request and reply topics
};

/// An expected request failure, with a message naming the service.
struct RequestError {
  RequestErrorCode code;
  std::string message;
};

/// Request and reply topic names of a service, e.g. "pbd/devices/ping".
struct ServiceTopicNames {
  std::string request;  ///< "rq/<service>Request"
  std::string reply;    ///< "rr/<service>Reply"
};
/// Topic names for `service` (no leading slash).
ServiceTopicNames service_topic_names(std::string_view service);

/// A fresh random client id (never 0).
std::uint64_t random_client_id();

/// Calls a service. Not thread-safe: one caller thread per Requester.
template <class Req, class Rep>
class Requester {
 public:
  Requester(const Participant& participant, std::string_view service)
      : service_(service),
        names_(service_topic_names(service)),
        req_topic_(participant, names_.request),
        rep_topic_(participant, names_.reply),
        writer_(participant, req_topic_, Qos::command()),
        reader_(participant, rep_topic_, Qos::command()),
        cond_(reader_, DDS_ANY_STATE),
        waitset_(participant),
        client_id_(random_client_id()) {
    waitset_.attach(cond_, 0);
  }

  /// True when at least one replier matched both topics.
  [[nodiscard]] bool service_matched() const {
    return writer_.matched_readers() > 0 && reader_.matched_writers() > 0;
  }

  /// Waits up to `timeout` for a replier to match; returns service_matched().
  bool wait_for_service(std::chrono::milliseconds timeout) const {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!service_matched()) {
      if (std::chrono::steady_clock::now() >= deadline) return false;
      dds_sleepfor(DDS_MSECS(5));
    }
    return true;
  }

  /// Sends `request` (its header is overwritten) and waits up to `timeout`
  /// for the matching reply. Replies to other requesters or to earlier,
  /// timed-out requests are discarded. Fails with kNoService when no replier
  /// is matched, before sending or while waiting (noticed within
  /// kMatchCheckInterval of DDS reporting the replier gone), else kTimeout.
  api::Result<Owned<Rep>, RequestError> call(Req& request, std::chrono::nanoseconds timeout) {
    using Clock = std::chrono::steady_clock;
    const auto deadline = Clock::now() + timeout;
    if (!service_matched()) {
      return api::Result<Owned<Rep>, RequestError>::fail(
          {RequestErrorCode::kNoService, "no replier for service '" + service_ + "'"});
    }
    request.header.client_id = client_id_;
    request.header.sequence_number = ++sequence_;
    writer_.write(request);
    Owned<Rep> reply;
    for (;;) {
      // A replier that is gone (its process killed, or stopped) will not
      // answer: say so at once instead of waiting out the deadline. Asked
      // before the take, so that a reply it sent before it went away is
      // still taken. The waitset wakes only for replies, so the wait is cut
      // into slices.
      const bool gone = !service_matched();
      bool valid = false;
      while (reader_.take_one(reply, valid)) {
        if (valid && reply->header.client_id == client_id_ &&
            reply->header.sequence_number == sequence_) {
          return api::Result<Owned<Rep>, RequestError>::ok(std::move(reply));
        }
      }
      if (gone) {
        return api::Result<Owned<Rep>, RequestError>::fail(
            {RequestErrorCode::kNoService, "the replier of service '" + service_ + "' went away before it replied"});
      }
      const auto left = deadline - Clock::now();
      if (left <= Clock::duration::zero()) break;
      waitset_.wait(std::min<Clock::duration>(left, kMatchCheckInterval));
    }
    return api::Result<Owned<Rep>, RequestError>::fail(
        {RequestErrorCode::kTimeout,
         "no reply from service '" + service_ + "' within " +
             std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(timeout).count()) +
             " ms"});
  }

  /// The random id this requester puts in its request headers.
  [[nodiscard]] std::uint64_t client_id() const noexcept { return client_id_; }

 private:
  /// How often a waiting call() checks that its replier is still matched.
  static constexpr std::chrono::milliseconds kMatchCheckInterval{100};

  std::string service_;
  ServiceTopicNames names_;
  Topic<Req> req_topic_;
  Topic<Rep> rep_topic_;
  Writer<Req> writer_;
  Reader<Rep> reader_;
  ReadCondition cond_;
  WaitSet waitset_;
  std::uint64_t client_id_;
  std::int64_t sequence_ = 0;
};

/// Answers a service: either attach condition() to a waitset and call
/// serve() when it triggers (handlers run on the caller's thread), or call
/// serve_on_arrival() once (handlers run on Cyclone's receive thread).
/// Not movable: a listener refers to it.
template <class Req, class Rep>
class Replier {
 public:
  Replier(const Replier&) = delete;
  Replier& operator=(const Replier&) = delete;
  Replier(Replier&&) = delete;
  Replier& operator=(Replier&&) = delete;
  ~Replier() = default;
  Replier(const Participant& participant, std::string_view service)
      : names_(service_topic_names(service)),
        req_topic_(participant, names_.request),
        rep_topic_(participant, names_.reply),
        reader_(participant, req_topic_, Qos::command()),
        writer_(participant, rep_topic_, Qos::command()),
        cond_(reader_, DDS_ANY_STATE) {}

  /// Triggers while requests are waiting.
  [[nodiscard]] const Entity& condition() const noexcept { return cond_; }

  /// Takes every waiting request and answers it: `handler(const Req&, Rep&)`
  /// fills the reply (whose header is then set from the request); pointers it
  /// stores in the reply must stay valid until handler returns to serve().
  /// Returns the number of requests answered.
  template <class F>
  std::size_t serve(F&& handler) {
    std::size_t answered = 0;
    while (reader_.take_each([&](const Req& req, const dds_sample_info_t& info) {
      if (!info.valid_data) return;
      Rep reply{};
      handler(req, reply);
      reply.header = req.header;
      writer_.write(reply);
      ++answered;
    }) == Reader<Req>::kMaxBatch) {
    }
    return answered;
  }

  /// Answers each request as it arrives, on Cyclone's receive thread: one
  /// thread hand-off less per request than a waitset. For cheap,
  /// non-blocking, thread-safe handlers (ping); same contract as serve().
  /// A reply that cannot be written is counted in failed_replies(), since
  /// nothing may throw into Cyclone's thread. Call at most once.
  template <class F>
  void serve_on_arrival(F handler) {
    on_arrival_ = [this, h = std::move(handler)]() mutable {
      try {
        serve(h);
      } catch (const std::exception&) {
        failed_replies_.fetch_add(1);
      }
    };
    std::unique_ptr<dds_listener_t, void (*)(dds_listener_t*)> l(dds_create_listener(&on_arrival_),
                                                                   &dds_delete_listener);
    dds_lset_data_available(l.get(), [](dds_entity_t, void* arg) {
      (*static_cast<std::function<void()>*>(arg))();
    });
    check(dds_set_listener(reader_.handle(), l.get()), "set request listener");
    on_arrival_();  // requests that came before the listener
  }

  /// Replies that could not be written from serve_on_arrival().
  [[nodiscard]] std::uint64_t failed_replies() const noexcept { return failed_replies_.load(); }

 private:
  // Declared first so that it outlives the reader whose listener calls it
  // (deleting the reader waits for a running callback).
  std::function<void()> on_arrival_;
  std::atomic<std::uint64_t> failed_replies_{0};
  ServiceTopicNames names_;
  Topic<Req> req_topic_;
  Topic<Rep> rep_topic_;
  Reader<Req> reader_;
  Writer<Rep> writer_;
  ReadCondition cond_;
};

}  // namespace pbd::common::dds
