#pragma once

// pbdctl's side of the gateway's HTTP API: the calls it makes (each turns a
// failed or refused answer into a Failure with pbdctl's exit code) and the
// small output helpers its commands share. httplib stays in client.cpp.

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

namespace pbd::pbdctl {

// Exit status (docs/gateway.md, pbdctl).
inline constexpr int kOk = 0;         ///< done
inline constexpr int kNotOk = 1;      ///< a service is down (health) or the job failed (submit)
inline constexpr int kNoGateway = 2;  ///< the gateway could not be reached or answered 5xx
inline constexpr int kUsage = 3;      ///< bad command line or unreadable input file
inline constexpr int kAuth = 4;       ///< the gateway refused the token (401/403)
inline constexpr int kRefused = 5;    ///< the gateway refused the request (other 4xx)

/// A failure with its exit code and one line for stderr.
struct Failure {
  int code;             ///< exit status (kNoGateway, ...)
  std::string message;  ///< without the "pbdctl: " prefix
};

/// The global options: which gateway, which token, tables or JSON.
struct Options {
  std::string gateway = "http://127.0.0.1:8080";  ///< base URL
  std::string token;                              ///< bearer token; empty: none sent
  bool json = false;                              ///< print the gateway's JSON, not tables
};

/// GETs `path` (with the token) and returns its JSON body; anything but a
/// 200 with JSON is a Failure.
nlohmann::json get_json(const Options& o, const std::string& path);

/// GET /v1/health (public: no token, 5 s to answer); its JSON body.
nlohmann::json get_health(const Options& o);

/// POSTs `body` as application/json to `path`, waiting up to
/// `read_timeout_s` for the answer; returns its JSON body. Anything but
/// `status` with JSON is a Failure (`what` names the answer when it is not
/// JSON: "the gateway's plan").
nlohmann::json post_json(const Options& o, const std::string& path, const nlohmann::json& body,
                         int status, int read_timeout_s, const std::string& what);

/// Called as an upload goes: bytes sent so far of `size`.
using UploadProgress = std::function<void(std::size_t sent, std::size_t size)>;

/// POSTs the file `tar` as application/x-tar to `path`, streamed from
/// disk; returns the 202 answer's JSON body (else a Failure). `done` runs
/// once the exchange is over, before its answer is looked at (to end a
/// progress line before an error is printed).
nlohmann::json post_tar(const Options& o, const std::string& path, const std::filesystem::path& tar,
                        const UploadProgress& progress, const std::function<void()>& done);

/// GETs `path` as a server-sent event stream until the gateway closes it:
/// `on_event` gets each event's JSON data (keep-alive comments and
/// unreadable events are skipped); `done` runs once the stream is over,
/// before a refused or broken stream is a Failure.
void stream_events(const Options& o, const std::string& path,
                   const std::function<void(const nlohmann::json&)>& on_event,
                   const std::function<void()>& done);

/// `s` percent-encoded for a path segment or query value.
[[nodiscard]] std::string url_encode(const std::string& s);

/// `v` with `digits` decimals ("%.*f").
[[nodiscard]] std::string fixed(double v, int digits);

/// Prints `j` with `print`, or as JSON with --json; returns kOk.
int print_doc(const Options& o, const nlohmann::json& j, void (*print)(const nlohmann::json&));

}  // namespace pbd::pbdctl
