#pragma once

// Request/reply over two DDS topics, named as ROS 2 names service topics:
// service "pbd/devices/ping" uses "rq/pbd/devices/pingRequest" and
// "rr/pbd/devices/pingReply". Both message types carry a
// pbd_msgs::msg::RequestHeader (`header` member) with the requester's random
// client id and a per-request sequence number; a requester keeps only the
// reply with its own id and number, so many requesters share one service.
//
// Matching is discovered by each side on its own: a requester can see the
// replier's endpoints before the replier has seen the requester's reply
// reader, and a volatile reply written then is lost. So the requester's reply
// reader carries its client id in USER_DATA, and a replier writes a reply only
// once its reply writer has matched that reader (or the requester is gone),
// as rmw_cyclonedds does for ROS 2 services.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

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

/// The reply reader's QoS for requester `client_id`: Qos::command() with the
/// id in USER_DATA, so that a replier can tell when it has matched that reader.
Qos reply_reader_qos(std::uint64_t client_id);

/// Which requesters' reply readers a replier's reply writer has matched.
/// Not thread-safe: used by one serving thread.
class ReplyReaders {
 public:
  /// How long a reply waits for its requester's reader to be matched.
  static constexpr std::chrono::milliseconds kMatchTimeout{5000};

  /// True once `reply_writer` has matched the reply reader of `client_id`.
  /// Waits up to kMatchTimeout, but only while `request_reader` still matches
  /// `request_writer` (the request's sender, from its sample info): a
  /// requester that went away will not match. False when the wait ran out;
  /// the reply is written anyway and counted.
  bool await(dds_entity_t reply_writer, dds_entity_t request_reader,
             dds_instance_handle_t request_writer, std::uint64_t client_id);

  /// Replies written before their requester's reader was matched.
  [[nodiscard]] std::uint64_t unmatched_replies() const noexcept { return unmatched_.load(); }

 private:
  /// Re-reads the client ids of every reader `reply_writer` matches.
  void refresh(dds_entity_t reply_writer);

  std::vector<std::uint64_t> ids_;  ///< matched reply readers' client ids
  std::vector<dds_instance_handle_t> handles_;
  std::atomic<std::uint64_t> unmatched_{0};  // read from other threads
};

/// Calls a service. Not thread-safe: one caller thread per Requester.
template <class Req, class Rep>
class Requester {
 public:
  Requester(const Participant& participant, std::string_view service)
      : service_(service),
        names_(service_topic_names(service)),
        req_topic_(participant, names_.request),
        rep_topic_(participant, names_.reply),
        client_id_(random_client_id()),
        writer_(participant, req_topic_, Qos::command()),
        reader_(participant, rep_topic_, reply_reader_qos(client_id_)),
        cond_(reader_, DDS_ANY_STATE),
        waitset_(participant) {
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
            {RequestErrorCode::kNoService,
             "the replier of service '" + service_ + "' went away before it replied"});
      }
      const auto left = deadline - Clock::now();
      if (left <= Clock::duration::zero()) break;
      waitset_.wait(std::min<Clock::duration>(left, kMatchCheckInterval));
    }
    return api::Result<Owned<Rep>, RequestError>::fail(
        {RequestErrorCode::kTimeout,
         "no reply from service '" + service_ + "' within " +
             std::to_string(
                 std::chrono::duration_cast<std::chrono::milliseconds>(timeout).count()) +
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
  std::uint64_t client_id_;  // before reader_, whose QoS carries it
  Writer<Req> writer_;
  Reader<Rep> reader_;
  ReadCondition cond_;
  WaitSet waitset_;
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
  /// Each request is handled once its requester's reply reader is matched
  /// (ReplyReaders::await): Cyclone announces a participant's readers in
  /// creation order, so the readers the requester made before its
  /// Requester are matched too, and what the handler starts publishing on
  /// volatile topics (a playback's first session event) reaches them.
  /// Returns the number of requests answered.
  template <class F>
  std::size_t serve(F&& handler) {
    std::size_t answered = 0;
    while (reader_.take_each([&](const Req& req, const dds_sample_info_t& info) {
      if (!info.valid_data) return;
      // Handled and answered even when the wait ran out: the requester may yet match.
      readers_.await(writer_.handle(), reader_.handle(), info.publication_handle,
                     req.header.client_id);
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
    dds_lset_data_available(
        l.get(), [](dds_entity_t, void* arg) { (*static_cast<std::function<void()>*>(arg))(); });
    check(dds_set_listener(reader_.handle(), l.get()), "set request listener");
    on_arrival_();  // requests that came before the listener
  }

  /// Replies that could not be written from serve_on_arrival().
  [[nodiscard]] std::uint64_t failed_replies() const noexcept { return failed_replies_.load(); }

  /// Replies written before their requester's reply reader was matched (it
  /// went away, or discovery took over ReplyReaders::kMatchTimeout).
  [[nodiscard]] std::uint64_t unmatched_replies() const noexcept {
    return readers_.unmatched_replies();
  }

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
  ReplyReaders readers_;
};

}  // namespace pbd::common::dds
