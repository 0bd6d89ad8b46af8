#include "job_routes.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <regex>
#include <sstream>

#include "bundle_intake.hpp"
#include "plan_report.hpp"

namespace pbd::gateway {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// Ids the gateway makes and accepts in paths that name directories.
bool valid_job_id(const std::string& id) {
  static const std::regex kId("[A-Za-z0-9][A-Za-z0-9_.-]{0,63}");
  return std::regex_match(id, kId) && id.find("..") == std::string::npos;
}

json job_links(const std::string& id) {
  const std::string self = "/v1/jobs/" + id;
  return {{"self", self}, {"events", self + "/events"}, {"report", self + "/report/"}};
}

json with_job_links(json job) {
  job["links"] = job_links(job.at("id").get<std::string>());
  return job;
}

std::string content_type_for(const fs::path& p) {
  static const std::map<std::string, std::string> kTypes = {{".html", "text/html; charset=utf-8"},
                                                            {".htm", "text/html; charset=utf-8"},
                                                            {".png", "image/png"},
                                                            {".jpg", "image/jpeg"},
                                                            {".jpeg", "image/jpeg"},
                                                            {".svg", "image/svg+xml"},
                                                            {".css", "text/css"},
                                                            {".js", "text/javascript"},
                                                            {".json", "application/json"},
                                                            {".txt", "text/plain; charset=utf-8"},
                                                            {".csv", "text/csv"},
                                                            {".bt", "application/octet-stream"},
                                                            {".ot", "application/octet-stream"}};
  const auto it = kTypes.find(p.extension().string());
  return it == kTypes.end() ? "application/octet-stream" : it->second;
}

/// The report file `rel` names below the job directory (report.html when
/// empty). Only plain relative names: each component of [A-Za-z0-9_.-] not
/// starting with '.', so no "..", no hidden files, no absolute path.
fs::path report_file(const std::string& rel) {
  static const std::regex kPart("[A-Za-z0-9_-][A-Za-z0-9_.-]{0,127}");
  fs::path file = rel.empty() ? fs::path("report.html") : fs::path();
  if (!rel.empty()) {
    std::stringstream parts(rel);
    std::string part;
    int n = 0;
    while (std::getline(parts, part, '/')) {
      if (!std::regex_match(part, kPart) || ++n > 8) {
        throw HttpError{404, "not_found", "no report file '" + rel + "'", "path"};
      }
      file /= part;
    }
  }
  return file;
}

std::string file_contents(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The playback rate of POST /v1/demonstrations?rate=R, else `fallback`.
double upload_rate(const httplib::Request& req, double fallback) {
  if (!req.has_param("rate")) return fallback;
  const std::string text = req.get_param_value("rate");
  char* end = nullptr;
  const double rate = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(rate) || rate < 0 || rate > 1000) {
    throw HttpError{
        400, "bad_request",
        "rate must be a number in [0, 1000] (0: as fast as possible), not '" + text + "'", "rate"};
  }
  return rate;
}

/// A new job's directory: whatever goes wrong before the job is handed
/// over, nothing stays.
struct JobDirCleanup {
  explicit JobDirCleanup(fs::path d) : dir(std::move(d)) {}
  fs::path dir;
  bool keep = false;
  JobDirCleanup(const JobDirCleanup&) = delete;
  JobDirCleanup& operator=(const JobDirCleanup&) = delete;
  JobDirCleanup(JobDirCleanup&&) = delete;
  JobDirCleanup& operator=(JobDirCleanup&&) = delete;
  ~JobDirCleanup() {
    std::error_code ec;
    if (!keep) fs::remove_all(dir, ec);
  }
};

}  // namespace

void JobRoutes::get_job(const httplib::Request& req, httplib::Response& res) {
  const std::string id = req.matches[1];
  const auto job = ctx_.backends.jobs->get(id);
  if (!job) throw HttpError{404, "not_found", "no job '" + id + "'", "id"};
  send_json(res, 200, with_job_links(job->doc));
}

void JobRoutes::job_events(const httplib::Request& req, httplib::Response& res) {
  const std::string id = req.matches[1];
  Board& jobs = *ctx_.backends.jobs;
  if (!jobs.get(id)) throw HttpError{404, "not_found", "no job '" + id + "'", "id"};
  res.set_header("Cache-Control", "no-cache");
  // One event per change of the job; a comment line every 15 s keeps
  // proxies from closing an idle stream; the stream ends after the job
  // reached succeeded or failed, or when the gateway stops.
  auto seen = std::make_shared<std::uint64_t>(0);
  auto idle = std::make_shared<int>(0);
  const std::atomic<bool>& stopping = ctx_.stopping;
  res.set_chunked_content_provider("text/event-stream", [&jobs, &stopping, id, seen, idle](
                                                            std::size_t, httplib::DataSink& sink) {
    if (stopping.load()) return false;
    const auto rev = jobs.wait_newer(id, *seen, std::chrono::milliseconds(1000));
    if (!rev) {
      if (stopping.load() || !jobs.get(id)) {
        sink.done();
        return true;
      }
      if (++*idle >= 15) {
        *idle = 0;
        const std::string ping = ": keep-alive\n\n";
        if (!sink.write(ping.data(), ping.size())) return false;
      }
      return sink.is_writable();
    }
    *idle = 0;
    *seen = rev->revision;
    const json job = with_job_links(rev->doc);
    const std::string event =
        "id: " + std::to_string(rev->revision) + "\nevent: job\ndata: " + job.dump() + "\n\n";
    if (!sink.write(event.data(), event.size())) return false;
    if (is_terminal_job_state(job.value("state", ""))) sink.done();
    return true;
  });
}

void JobRoutes::job_report(const httplib::Request& req, httplib::Response& res) {
  const std::string id = req.matches[1];
  const std::string rel = req.matches.size() > 2 ? std::string(req.matches[2]) : "";
  if (!valid_job_id(id)) throw HttpError{404, "not_found", "no job '" + id + "'", "id"};
  const fs::path file = report_file(rel);
  // The resolved path (symlinks followed) must still lie inside the job
  // directory.
  const fs::path dir = ctx_.settings.jobs_dir / id;
  std::error_code ec;
  const fs::path root = fs::canonical(dir, ec);
  if (ec) {
    if (!ctx_.backends.jobs->get(id))
      throw HttpError{404, "not_found", "no job '" + id + "'", "id"};
    throw HttpError{404, "not_found", "job '" + id + "' has no report yet", "id"};
  }
  const fs::path target = fs::canonical(root / file, ec);
  const auto [end, _] = std::mismatch(root.begin(), root.end(), target.begin(), target.end());
  if (ec || end != root.end() || !fs::is_regular_file(target)) {
    if (rel.empty()) throw HttpError{404, "not_found", "job '" + id + "' has no report yet", "id"};
    throw HttpError{404, "not_found", "no report file '" + rel + "'", "path"};
  }
  std::string body = file_contents(target);
  // The page itself gets the plans made from the job's model since it
  // was written (learning writes it before any plan exists).
  if (file == fs::path("report.html")) {
    const auto job = ctx_.backends.jobs->get(id);
    const json& model = job ? job->doc.value("model", json()) : json();
    if (model.is_object()) {
      body = insert_before_body_end(
          std::move(body),
          plans_section_html(plans_of_model(ctx_.backends.plans->all(), model.value("id", ""),
                                            model.value("version", 0))));
      res.set_header("Cache-Control", "no-cache");
    }
  }
  res.status = 200;
  res.set_header("X-Content-Type-Options", "nosniff");
  res.set_content(body, content_type_for(target));
}

std::size_t JobRoutes::receive_upload(const httplib::ContentReader& reader, const fs::path& tar,
                                      httplib::Response& res) {
  const std::size_t limit = ctx_.settings.upload_limit_bytes;
  std::size_t received = 0;
  bool too_large = false;
  bool write_failed = false;
  std::ofstream out(tar, std::ios::binary);
  const bool ok = reader([&](const char* data, std::size_t len) {
    received += len;
    if (received > limit) {
      too_large = true;
      return false;
    }
    out.write(data, static_cast<std::streamsize>(len));
    if (!out) {
      write_failed = true;
      return false;
    }
    return true;
  });
  if (too_large) {
    res.set_header("Connection", "close");
    throw HttpError{413, "payload_too_large",
                    "the bundle is larger than gateway.upload_limit_bytes (" +
                        std::to_string(limit) + " bytes)",
                    "body"};
  }
  if (write_failed)
    throw HttpError{500, "internal", "cannot write the upload under " + tar.parent_path().string(),
                    ""};
  if (!ok)
    throw HttpError{400, "bad_request",
                    "the upload ended early (" + std::to_string(received) + " bytes read)", "body"};
  return received;
}

void JobRoutes::post_demonstration(const httplib::Request& req, httplib::Response& res,
                                   const httplib::ContentReader& reader) {
  const std::string type = req.get_header_value("Content-Type");
  if (type.rfind("application/x-tar", 0) != 0) {
    throw HttpError{
        415, "unsupported_media_type",
        "a demonstration bundle is uploaded as 'Content-Type: application/x-tar', not '" + type +
            "'",
        "Content-Type"};
  }
  const double rate = upload_rate(req, ctx_.settings.job_rate);
  const std::string id = new_id("job");
  const fs::path job_dir = ctx_.settings.jobs_dir / id;
  fs::create_directories(job_dir);
  JobDirCleanup cleanup{job_dir};

  const fs::path tar = job_dir / "upload.tar";
  const std::size_t received = receive_upload(reader, tar, res);
  ctx_.metrics.add_upload_bytes(static_cast<double>(received));
  if (received == 0)
    throw HttpError{400, "bad_bundle", "the request body is empty; send the bundle as a .tar",
                    "body"};

  auto checked = unpack_and_validate(tar, job_dir / "bundle", ctx_.settings.upload_limit_bytes);
  fs::remove(tar);
  if (!checked) throw HttpError{400, "bad_bundle", checked.error().message, checked.error().field};
  const fs::path bundle_root = checked.value().root;

  const json job = {{"id", id},
                    {"state", "queued"},
                    {"progress", 0.0},
                    {"stage", "bundle accepted; handing it to pbd-learning"},
                    {"message", ""},
                    {"model", nullptr},
                    {"detail", {{"bundle", checked.value().summary}, {"bytes", received}}},
                    {"updated_at", now_utc()},
                    {"learning_alive", true}};
  start_job(job, StartJobArgs{id, fs::absolute(bundle_root), fs::absolute(job_dir), rate}, res,
            cleanup.keep);
}

void JobRoutes::start_job(const json& job, const StartJobArgs& args, httplib::Response& res,
                          bool& keep) {
  const std::string& id = args.job_id;
  // On the board before the call: learning may publish the job's first
  // status before its reply arrives, and that status must win.
  ctx_.backends.jobs->put(id, job);
  const auto out = ctx_.backends.start_job(args, ctx_.settings.start_job_timeout);
  switch (out.kind) {
    case CallOutcome::Kind::kOk: {
      keep = true;
      res.set_header("Location", "/v1/jobs/" + id);
      send_json(res, 202, with_job_links(ctx_.backends.jobs->get(id)->doc));
      return;
    }
    case CallOutcome::Kind::kTimeout:
      // pbd-learning may still take the job: keep it, say so.
      keep = true;
      throw HttpError{504, "timeout",
                      out.message + "; job '" + id + "' may still start (GET /v1/jobs/" + id + ")",
                      ""};
    case CallOutcome::Kind::kRejected:
      ctx_.backends.jobs->erase(id);
      throw HttpError{400, "bad_bundle", "pbd-learning refused the job: " + out.message, out.field};
    case CallOutcome::Kind::kUnavailable:
      ctx_.backends.jobs->erase(id);
      throw HttpError{503, "unavailable", "pbd-learning is not running: " + out.message, ""};
    case CallOutcome::Kind::kInternal:
      ctx_.backends.jobs->erase(id);
      throw HttpError{502, "upstream_error", "pbd-learning failed to start the job: " + out.message,
                      out.field};
  }
}

}  // namespace pbd::gateway
