#pragma once

// The gateway's Prometheus metrics (GET /metrics, text format 0.0.4),
// kept with prometheus-cpp behind this interface:
//   pbd_gateway_http_requests_total{route,method,status}      counter
//   pbd_gateway_http_request_duration_seconds{route}         histogram, s
//   pbd_gateway_upload_bytes_total                            counter, bytes
//   pbd_gateway_jobs{state}                                   gauge (jobs the gateway knows)
//   pbd_service_up{service}                                   gauge, 1 up / 0 down
// `route` is the route pattern ("/v1/models/{id}"), never the raw path, so
// that the number of series stays bounded.

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace pbd::gateway {

/// The gateway's metric registry. Thread-safe; one per HttpApi.
class Metrics {
 public:
  /// Registers the families above (no series yet).
  Metrics();
  ~Metrics();
  Metrics(const Metrics&) = delete;
  Metrics& operator=(const Metrics&) = delete;

  /// Counts one answered request and its latency (`seconds`, from the end
  /// of the request headers to the end of the response). Thread-safe.
  void observe_request(const std::string& route, const std::string& method, int status,
                       double seconds);
  /// Counts `bytes` of demonstration upload written to disk. Thread-safe.
  void add_upload_bytes(double bytes);
  /// The text exposition, with the gauges set from these snapshots first:
  /// job count per state, and (service name, up) per service.
  [[nodiscard]] std::string render(const std::map<std::string, int>& jobs_by_state,
                                   const std::vector<std::pair<std::string, bool>>& services_up);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::gateway
