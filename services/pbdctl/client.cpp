#include "client.hpp"

#include <httplib.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <vector>

namespace pbd::pbdctl {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

httplib::Headers headers(const Options& o) {
  httplib::Headers h;
  if (!o.token.empty()) h.emplace("Authorization", "Bearer " + o.token);
  return h;
}

std::unique_ptr<httplib::Client> client(const Options& o, int read_timeout_s = 30) {
  auto cli = std::make_unique<httplib::Client>(o.gateway);
  cli->set_connection_timeout(3);
  cli->set_read_timeout(read_timeout_s);
  cli->set_write_timeout(60);
  return cli;
}

/// Turns a failed or non-2xx answer into a Failure naming the error and field.
[[noreturn]] void fail_answer(const Options& o, const httplib::Result& res) {
  if (!res) {
    throw Failure{kNoGateway, "cannot reach the gateway at " + o.gateway + ": " +
                                  httplib::to_string(res.error())};
  }
  const json body = json::parse(res->body, nullptr, false);
  std::string what = res->body.substr(0, 200);
  if (!body.is_discarded() && body.contains("error")) {
    const auto& e = body.at("error");
    what = e.value("code", "") + ": " + e.value("message", "");
    if (e.contains("field") && e.at("field").is_string())
      what += " (field " + e.at("field").get<std::string>() + ")";
  }
  const int code = res->status == 401 || res->status == 403 ? kAuth
                   : res->status >= 500                     ? kNoGateway
                                                            : kRefused;
  std::string hint;
  if (res->status == 401 && o.token.empty()) hint = "; give a token with --token or $PBD_TOKEN";
  throw Failure{code, "gateway answered HTTP " + std::to_string(res->status) + " " + what + hint};
}

/// The JSON body of an answer with `status`; else a Failure (`what` names
/// the answer when it is not JSON).
json answer_json(const Options& o, const httplib::Result& res, int status,
                 const std::string& what) {
  if (!res || res->status != status) fail_answer(o, res);
  json body = json::parse(res->body, nullptr, false);
  if (body.is_discarded()) throw Failure{kNoGateway, what + " is not JSON"};
  return body;
}

/// Hands each complete event in `buffer` (events end with a blank line)
/// with a JSON data line to `on_event`, keeping the incomplete rest.
void take_events(std::string& buffer, const std::function<void(const json&)>& on_event) {
  for (auto end = buffer.find("\n\n"); end != std::string::npos; end = buffer.find("\n\n")) {
    const std::string event = buffer.substr(0, end);
    buffer.erase(0, end + 2);
    std::istringstream lines(event);
    std::string line;
    std::string payload;
    while (std::getline(lines, line)) {
      if (line.rfind("data: ", 0) == 0) payload += line.substr(6);
    }
    if (payload.empty()) continue;  // a keep-alive comment
    const json j = json::parse(payload, nullptr, false);
    if (j.is_discarded()) continue;
    on_event(j);
  }
}

}  // namespace

json get_json(const Options& o, const std::string& path) {
  auto cli = client(o);
  auto res = cli->Get(path, headers(o));
  return answer_json(o, res, 200, "the gateway's answer to " + path);
}

json get_health(const Options& o) {
  auto cli = client(o, 5);
  auto res = cli->Get("/v1/health");
  return answer_json(o, res, 200, "the gateway's health");
}

json post_json(const Options& o, const std::string& path, const json& body, int status,
               int read_timeout_s, const std::string& what) {
  auto cli = client(o, read_timeout_s);
  auto res = cli->Post(path, headers(o), body.dump(), "application/json");
  return answer_json(o, res, status, what);
}

json post_tar(const Options& o, const std::string& path, const fs::path& tar,
              const UploadProgress& progress, const std::function<void()>& done) {
  const auto size = fs::file_size(tar);
  auto file = std::make_shared<std::ifstream>(tar, std::ios::binary);
  if (!*file) throw Failure{kUsage, "cannot read " + tar.string()};
  auto cli = client(o, 120);  // unpacking and validating a large bundle takes a while
  auto res = cli->Post(
      path, headers(o), static_cast<std::size_t>(size),
      [&](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
        std::vector<char> buf(std::min<std::size_t>(length, 1 << 16));
        file->seekg(static_cast<std::streamoff>(offset));
        file->read(buf.data(), static_cast<std::streamsize>(buf.size()));
        const auto n = static_cast<std::size_t>(file->gcount());
        if (n == 0) return false;
        sink.write(buf.data(), n);
        progress(offset + n, static_cast<std::size_t>(size));
        return true;
      },
      "application/x-tar");
  done();
  return answer_json(o, res, 202, "the gateway's answer to the upload");
}

void stream_events(const Options& o, const std::string& path,
                   const std::function<void(const json&)>& on_event,
                   const std::function<void()>& done) {
  std::string buffer;
  auto cli = client(o, 60);  // the gateway sends a comment every 15 s
  httplib::Headers h = headers(o);
  h.emplace("Accept", "text/event-stream");
  int status = 0;
  auto res = cli->Get(
      path, h,
      [&](const httplib::Response& r) {
        status = r.status;
        return true;
      },
      [&](const char* data, std::size_t len) {
        buffer.append(data, len);
        if (status == 200) take_events(buffer, on_event);
        return true;
      });
  done();
  if (!res) fail_answer(o, res);
  if (status != 200) {
    res->body = buffer;
    fail_answer(o, res);
  }
}

std::string url_encode(const std::string& s) {
  std::string out;
  for (const unsigned char c : s) {
    if (std::isalnum(c) != 0 || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", c);
      out += buf;
    }
  }
  return out;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

int print_doc(const Options& o, const json& j, void (*print)(const json&)) {
  if (o.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    print(j);
  }
  return kOk;
}

}  // namespace pbd::pbdctl
