// Integration: POST /v1/demonstrations: an upload starts a job; bad, oversized and
// refused uploads store nothing.
// The fixture and how the gateway is tested alone: gateway_fixture.hpp.

#include "gateway_fixture.hpp"

namespace pbd::test {
namespace {

TEST_F(GatewayTest, UploadStartsAJob) {
  const auto& bundle = test_bundle();
  std::mutex mu;
  std::vector<std::array<std::string, 3>> requests;  // job_id, bundle_path, job_dir
  StartJobPeer learning(
      participant_, common::kStartJobService,
      [&](const pbd_msgs_srv_dds__StartJob_Request_& rq, pbd_msgs_srv_dds__StartJob_Response_& rp) {
        std::lock_guard lock(mu);
        requests.push_back(
            {common::str(rq.job_id), common::str(rq.bundle_path), common::str(rq.job_dir)});
        rp.status = 0;
        rp.message = const_cast<char*>("");
        rp.field = const_cast<char*>("");
      });
  const json job =
      expect_response(post_tar(file_text(bundle.tar)), "/v1/demonstrations", "post", 202);
  ASSERT_FALSE(job.is_null());
  const std::string id = job.at("id");
  EXPECT_EQ(job.at("state"), "queued");
  EXPECT_EQ(job.at("detail").at("bundle").at("task"), "pour");
  ASSERT_EQ(requests.size(), 1U);
  EXPECT_EQ(requests[0][0], id);
  EXPECT_EQ(fs::path(requests[0][2]), fs::absolute(jobs_dir_ / id));
  EXPECT_TRUE(fs::exists(fs::path(requests[0][1]) / "manifest.json")) << requests[0][1];
  EXPECT_EQ(file_text(fs::path(requests[0][1]) / "manifest.json"),
            file_text(bundle.dir / "manifest.json"));
  EXPECT_FALSE(fs::exists(jobs_dir_ / id / "upload.tar")) << "the upload is removed once unpacked";
  // The job shows learning's status once it publishes one.
  StatePublisher pub(participant_);
  pub.job(id, "playing", 0.1, "playing");
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/v1/jobs/" + id);
        return r && r->status == 200 && json::parse(r->body).at("state") == "playing";
      },
      kGuard));
  (void)expect_response(get("/v1/jobs/" + id), "/v1/jobs/{id}", "get", 200);
}

// Long (about 90 lines) on purpose: one list of refusals, each followed by
// the check that nothing was stored, against one stand-in learning whose
// count at the end shows that none of them reached it.
TEST_F(GatewayTest, BadUploadsAreRefusedAndNothingIsStored) {
  const auto& bundle = test_bundle();
  std::atomic<int> started{0};
  StartJobPeer learning(
      participant_, common::kStartJobService,
      [&](const pbd_msgs_srv_dds__StartJob_Request_&, pbd_msgs_srv_dds__StartJob_Response_& rp) {
        ++started;
        rp.message = const_cast<char*>("");
        rp.field = const_cast<char*>("");
      });
  const std::string tar = file_text(bundle.tar);
  // Truncated archive.
  auto res = post_tar(tar.substr(0, tar.size() / 2));
  json body = expect_response(res, "/v1/demonstrations", "post", 400);
  EXPECT_EQ(body.at("error").at("code"), "bad_bundle");
  EXPECT_TRUE(body.at("error").at("field").is_string())
      << "names the entry where the archive breaks off";
  EXPECT_NE(body.at("error").at("message").get<std::string>().find("runcated"), std::string::npos)
      << body.dump();
  EXPECT_EQ(res->body.find(jobs_dir_.string()), std::string::npos)
      << "no server paths in errors: " << res->body;
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // Not a tar at all.
  expect_response(post_tar(std::string(4096, 'z')), "/v1/demonstrations", "post", 400);
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // A manifest of an unknown format version: named by file and field.
  const fs::path edited = dir_ / "v7";
  fs::copy(bundle.dir, edited, fs::copy_options::recursive);
  json manifest = json::parse(file_text(edited / "manifest.json"));
  manifest["format_version"] = 7;
  std::ofstream(edited / "manifest.json") << manifest.dump();
  bundle::write_bundle_tar(edited, dir_ / "v7.tar");
  res = post_tar(file_text(dir_ / "v7.tar"));
  expect_error(res, "/v1/demonstrations", "post", 400, "bad_bundle",
               "manifest.json:format_version");
  EXPECT_NE(json::parse(res->body).at("error").at("message").get<std::string>().find("7"),
            std::string::npos);
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // Over the size limit, with a Content-Length: refused before the body is
  // read (the client has sent only part of it) ...
  const auto error_of = [&](const RawAnswer& a) {
    const json body = json::parse(a.body, nullptr, false);
    EXPECT_EQ(spec_.validate(spec_.schema("Error"), body), std::vector<std::string>{}) << a.body;
    return body.is_discarded() ? json() : body.at("error");
  };
  const std::string upload_head =
      "POST /v1/demonstrations HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/x-tar\r\n";
  RawAnswer raw = raw_http(port_, upload_head + "Authorization: Bearer " + kSubmitToken +
                                      "\r\nContent-Length: " + std::to_string(kUploadLimit + 1) +
                                      "\r\n\r\n" + std::string(65536, 'x'));
  EXPECT_EQ(raw.status, 413) << raw.head;
  EXPECT_EQ(error_of(raw).value("field", ""), "body");
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // ... and with "Expect: 100-continue" (curl's way), before the client sends it.
  raw = raw_http(port_, upload_head + "Authorization: Bearer " + kSubmitToken +
                            "\r\nContent-Length: " + std::to_string(kUploadLimit + 1) +
                            "\r\nExpect: 100-continue\r\n\r\n");
  EXPECT_EQ(raw.status, 413) << raw.head;
  raw = raw_http(port_, upload_head + "Content-Length: 1000\r\nExpect: 100-continue\r\n\r\n");
  EXPECT_EQ(raw.status, 401) << raw.head;
  EXPECT_EQ(error_of(raw).value("field", ""), "Authorization");
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // ... and chunked, without one (refused while streaming).
  const std::string big(kUploadLimit + 1, 'x');
  auto cli = client(60);
  res = cli.Post(
      "/v1/demonstrations", bearer(kSubmitToken),
      [&](std::size_t offset, httplib::DataSink& sink) {
        if (offset >= big.size()) {
          sink.done();
          return true;
        }
        const std::size_t n = std::min<std::size_t>(1 << 16, big.size() - offset);
        return sink.write(big.data() + offset, n);
      },
      "application/x-tar");
  if (res) {  // the gateway may close before the client has read the answer
    expect_error(res, "/v1/demonstrations", "post", 413, "payload_too_large", "body");
  }
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // Wrong content type, empty body, bad rate (small bodies: refused unread).
  const std::string small = tar.substr(0, 1024);
  expect_error(client().Post("/v1/demonstrations", bearer(kSubmitToken), small, "application/json"),
               "/v1/demonstrations", "post", 415, "unsupported_media_type", "Content-Type");
  expect_error(post_tar(""), "/v1/demonstrations", "post", 400, "bad_bundle", "body");
  expect_error(client().Post("/v1/demonstrations?rate=fast", bearer(kSubmitToken), small,
                             "application/x-tar"),
               "/v1/demonstrations", "post", 400, "bad_request", "rate");
  EXPECT_TRUE(entries(jobs_dir_).empty());
  EXPECT_EQ(started.load(), 0) << "no bad bundle reached learning";
  // The gateway still serves.
  (void)expect_response(get("/v1/health", ""), "/v1/health", "get", 200);
}

TEST_F(GatewayTest, UploadWhileLearningIsDownIs503AndStoresNothing) {
  const auto res = post_tar(file_text(test_bundle().tar));
  expect_error(res, "/v1/demonstrations", "post", 503, "unavailable", "");
  EXPECT_TRUE(entries(jobs_dir_).empty());
  // Learning refusing the job: its field comes back.
  StartJobPeer learning(
      participant_, common::kStartJobService,
      [](const pbd_msgs_srv_dds__StartJob_Request_&, pbd_msgs_srv_dds__StartJob_Response_& rp) {
        rp.status = 1;
        rp.message = const_cast<char*>("rate 0 is not allowed here");
        rp.field = const_cast<char*>("rate");
      });
  expect_error(post_tar(file_text(test_bundle().tar)), "/v1/demonstrations", "post", 400,
               "bad_bundle", "rate");
  EXPECT_TRUE(entries(jobs_dir_).empty());
}

}  // namespace
}  // namespace pbd::test
