#pragma once

// The learning jobs: POST /v1/demonstrations (a bundle upload, streamed to
// disk, unpacked, validated and handed to pbd-learning), GET /v1/jobs/{id},
// its server-sent event stream and the files of its report.

#include <filesystem>
#include <string>

#include "http_context.hpp"

namespace pbd::gateway {

/// The job routes' handlers.
class JobRoutes {
 public:
  /// `ctx` must outlive this.
  explicit JobRoutes(HttpContext& ctx) : ctx_(ctx) {}

  /// GET /v1/jobs/{id}: the job board's latest document, with links.
  void get_job(const httplib::Request& req, httplib::Response& res);
  /// GET /v1/jobs/{id}/events: one event per change of the job until it
  /// ends (text/event-stream).
  void job_events(const httplib::Request& req, httplib::Response& res);
  /// GET /v1/jobs/{id}/report/{path}: a file of the job's report (the
  /// page by default, with the plans made from the job's model since).
  void job_report(const httplib::Request& req, httplib::Response& res);
  /// POST /v1/demonstrations: the body, read through `reader`, is the
  /// bundle; answers 202 with the queued job.
  void post_demonstration(const httplib::Request& req, httplib::Response& res,
                          const httplib::ContentReader& reader);

 private:
  /// Streams the body to `tar` (at most gateway.upload_limit_bytes);
  /// returns the bytes received. Throws HttpError when it cannot.
  std::size_t receive_upload(const httplib::ContentReader& reader, const std::filesystem::path& tar,
                             httplib::Response& res);
  /// Puts job `job` on the board and calls pbd-learning's start_job;
  /// answers 202, or throws HttpError (the board entry is erased unless the
  /// job may still start). Sets `keep` when the job directory stays.
  void start_job(const nlohmann::json& job, const StartJobArgs& args, httplib::Response& res,
                 bool& keep);

  HttpContext& ctx_;
};

}  // namespace pbd::gateway
