#include "metrics.hpp"

#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>
#include <prometheus/text_serializer.h>

#include <map>
#include <mutex>
#include <sstream>
#include <tuple>

namespace pbd::gateway {

struct Metrics::Impl {
  std::shared_ptr<prometheus::Registry> registry = std::make_shared<prometheus::Registry>();
  prometheus::Family<prometheus::Counter>& requests =
      prometheus::BuildCounter()
          .Name("pbd_gateway_http_requests_total")
          .Help("HTTP requests answered, by route pattern, method and status")
          .Register(*registry);
  prometheus::Family<prometheus::Histogram>& latency =
      prometheus::BuildHistogram()
          .Name("pbd_gateway_http_request_duration_seconds")
          .Help("time from the end of the request headers to the end of the response, s")
          .Register(*registry);
  prometheus::Family<prometheus::Counter>& upload =
      prometheus::BuildCounter()
          .Name("pbd_gateway_upload_bytes_total")
          .Help("bytes of demonstration bundles written to disk")
          .Register(*registry);
  prometheus::Family<prometheus::Gauge>& jobs = prometheus::BuildGauge()
                                                    .Name("pbd_gateway_jobs")
                                                    .Help("jobs the gateway knows, by state")
                                                    .Register(*registry);
  prometheus::Family<prometheus::Gauge>& up =
      prometheus::BuildGauge()
          .Name("pbd_service_up")
          .Help("1 when the service's heartbeat is current, else 0")
          .Register(*registry);
  prometheus::Counter& upload_bytes = upload.Add({});
  std::mutex render_mu;  // gauges are set and read as one snapshot
};

Metrics::Metrics() : impl_(std::make_unique<Impl>()) {}
Metrics::~Metrics() = default;

void Metrics::observe_request(const std::string& route, const std::string& method, int status,
                              double seconds) {
  static const prometheus::Histogram::BucketBoundaries kBuckets = {
      0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1,
      0.25,   0.5,   1.0,    2.5,   5.0,  10.0,  30.0, 60.0};
  // Family::Add hashes the labels under the family's lock; each request
  // thread keeps the series it used, so that the hot path is two atomics.
  struct Series {
    prometheus::Counter* count;
    prometheus::Histogram* latency;
  };
  thread_local std::map<std::tuple<std::string, std::string, int>, Series> t_series;
  thread_local const Impl* t_owner = nullptr;
  if (t_owner != impl_.get()) {  // another Metrics object (tests): start over
    t_series.clear();
    t_owner = impl_.get();
  }
  auto key = std::make_tuple(route, method, status);
  auto it = t_series.find(key);
  if (it == t_series.end()) {
    Series s{&impl_->requests.Add(
                 {{"route", route}, {"method", method}, {"status", std::to_string(status)}}),
             &impl_->latency.Add({{"route", route}}, kBuckets)};
    it = t_series.emplace(std::move(key), s).first;
  }
  it->second.count->Increment();
  it->second.latency->Observe(seconds);
}

void Metrics::add_upload_bytes(double bytes) { impl_->upload_bytes.Increment(bytes); }

std::string Metrics::render(const std::map<std::string, int>& jobs_by_state,
                            const std::vector<std::pair<std::string, bool>>& services_up) {
  std::lock_guard lock(impl_->render_mu);
  static const char* kStates[] = {"queued",  "playing",   "analysing",
                                  "storing", "succeeded", "failed"};
  for (const char* s : kStates) impl_->jobs.Add({{"state", s}}).Set(0);
  for (const auto& [state, n] : jobs_by_state) impl_->jobs.Add({{"state", state}}).Set(n);
  for (const auto& [service, is_up] : services_up)
    impl_->up.Add({{"service", service}}).Set(is_up ? 1 : 0);
  std::ostringstream out;
  prometheus::TextSerializer().Serialize(out, impl_->registry->Collect());
  return out.str();
}

}  // namespace pbd::gateway
