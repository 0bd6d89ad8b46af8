#pragma once

// A test's stand-in for a service on DDS: answers one request/reply service
// on its own thread (a waitset loop) with a handler, e.g. the pbd-learning
// start_job that the gateway test plays, or a ping echo. Header-only; the
// test links pbd::common.

#include <atomic>
#include <chrono>
#include <functional>
#include <thread>
#include <utility>

#include <string>

#include "pbd/common/dds.hpp"
#include "pbd/common/request_reply.hpp"

namespace pbd::test {

/// Serves `service` with `handler` until destroyed; answers only while
/// `serving` is true (requests wait meanwhile); `answered` counts replies.
template <class Req, class Rep>
class ServicePeer {
 public:
  using Handler = std::function<void(const Req&, Rep&)>;
  ServicePeer(const common::dds::Participant& p, const std::string& service, Handler handler)
      : handler_(std::move(handler)), replier_(p, service), guard_(p), ws_(p), thread_([this] {
          run();
        }) {}
  ~ServicePeer() {
    stop_ = true;
    guard_.trigger();
    thread_.join();
  }
  ServicePeer(const ServicePeer&) = delete;
  ServicePeer& operator=(const ServicePeer&) = delete;

  std::atomic<bool> serving{true};
  std::atomic<int> answered{0};

 private:
  void run() {
    ws_.attach(guard_, 0);
    ws_.attach(replier_.condition(), 1);
    while (!stop_) {
      ws_.wait(std::chrono::milliseconds(20));
      if (!serving) continue;
      answered += static_cast<int>(replier_.serve(handler_));
    }
  }
  Handler handler_;
  common::dds::Replier<Req, Rep> replier_;
  common::dds::GuardCondition guard_;
  common::dds::WaitSet ws_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace pbd::test
