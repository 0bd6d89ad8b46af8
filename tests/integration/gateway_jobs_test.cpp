// Integration: GET /v1/jobs/{id}, its event stream and its report: the job board as
// learning publishes it, a learning that goes away, the plans a served
// report carries, no path traversal.
// The fixture and how the gateway is tested alone: gateway_fixture.hpp.

#include "gateway_fixture.hpp"

namespace pbd::test {
namespace {

// Long (about 85 lines) on purpose: the stream is followed on its own
// thread while this one advances the job, then a finished job's stream is
// read; the two halves share the job's history, so it stays one test.
TEST_F(GatewayTest, JobStatusAndItsEventStream) {
  StatePublisher pub(participant_);
  expect_error(get("/v1/jobs/job-a"), "/v1/jobs/{id}", "get", 404, "not_found", "id");
  expect_error(get("/v1/jobs/job-a/events"), "/v1/jobs/{id}/events", "get", 404, "not_found", "id");
  pub.job("job-a", "playing", 0.25, "playing the bundle");
  json job;
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/v1/jobs/job-a");
        return r && r->status == 200;
      },
      kGuard));
  job = expect_response(get("/v1/jobs/job-a"), "/v1/jobs/{id}", "get", 200);
  EXPECT_EQ(job.at("state"), "playing");
  EXPECT_DOUBLE_EQ(job.at("progress").get<double>(), 0.25);
  EXPECT_EQ(job.at("detail").at("gestures"), 4);
  EXPECT_TRUE(job.at("model").is_null());
  EXPECT_EQ(job.at("links").at("events"), "/v1/jobs/job-a/events");

  // Follow the stream while the job advances; it ends after "succeeded".
  std::mutex mu;
  std::vector<json> events;
  std::string content_type;
  std::atomic<bool> ended{false};
  std::thread reader([&] {
    auto cli = client(20);
    std::string buffer;
    auto res = cli.Get(
        "/v1/jobs/job-a/events", bearer(kReadToken),
        [&](const httplib::Response& r) {
          content_type = r.get_header_value("Content-Type");
          return true;
        },
        [&](const char* data, std::size_t len) {
          buffer.append(data, len);
          for (auto end = buffer.find("\n\n"); end != std::string::npos;
               end = buffer.find("\n\n")) {
            std::istringstream lines(buffer.substr(0, end));
            buffer.erase(0, end + 2);
            std::string line;
            std::string event;
            std::string data_line;
            while (std::getline(lines, line)) {
              if (line.rfind("event: ", 0) == 0) event = line.substr(7);
              if (line.rfind("data: ", 0) == 0) data_line = line.substr(6);
            }
            if (event.empty()) continue;
            EXPECT_EQ(event, "job");
            std::lock_guard lock(mu);
            events.push_back(json::parse(data_line));
          }
          return true;
        });
    EXPECT_TRUE(res) << httplib::to_string(res.error());
    ended = true;
  });
  ASSERT_TRUE(eventually(
      [&] {
        std::lock_guard lock(mu);
        return !events.empty();
      },
      kGuard));
  pub.job("job-a", "analysing", 0.6, "analysing attention point 2");
  ASSERT_TRUE(eventually(
      [&] {
        std::lock_guard lock(mu);
        return events.size() >= 2;
      },
      kGuard));
  pub.job("job-a", "succeeded", 1.0, "stored", "model-pour", 3);
  ASSERT_TRUE(eventually([&] { return ended.load(); }, kGuard))
      << "the stream ends after succeeded";
  reader.join();
  EXPECT_EQ(content_type, "text/event-stream");
  ASSERT_EQ(events.size(), 3U);
  EXPECT_EQ(events[0].at("state"), "playing");
  EXPECT_EQ(events[1].at("state"), "analysing");
  EXPECT_EQ(events[2].at("state"), "succeeded");
  for (const auto& e : events)
    EXPECT_EQ(spec_.validate(spec_.schema("Job"), e), std::vector<std::string>{}) << e.dump();
  EXPECT_EQ(events[2].at("model"), (json{{"id", "model-pour"}, {"version", 3}}));

  // A finished job's stream is its last status, then the end.
  auto res = client().Get("/v1/jobs/job-a/events", bearer(kReadToken));
  ASSERT_TRUE(res);
  EXPECT_EQ(std::count(res->body.begin(), res->body.end(), '\n'), 4) << res->body;
  EXPECT_NE(res->body.find("\"succeeded\""), std::string::npos);
}

TEST_F(GatewayTest, JobsOfAGoneLearningAreMarkedUntilItPublishesAgain) {
  auto pub = std::make_unique<StatePublisher>(participant_);
  pub->job("job-k", "analysing", 0.5, "analysing attention point 1");
  pub->job("job-f", "succeeded", 1.0, "stored", "model-k", 1);
  const auto job = [&](const std::string& id) {
    auto r = get("/v1/jobs/" + id);
    return r && r->status == 200 ? json::parse(r->body) : json::object();
  };
  ASSERT_TRUE(eventually(
      [&] { return job("job-k").value("state", "") == "analysing" && !job("job-f").empty(); },
      kGuard));
  EXPECT_TRUE(job("job-k").at("learning_alive").get<bool>());

  // The writer goes as it would with pbd-learning's process: the unfinished
  // job is marked, its state and stage kept; the finished one is left alone.
  pub.reset();
  ASSERT_TRUE(eventually([&] { return !job("job-k").value("learning_alive", true); }, kGuard));
  const json gone = expect_response(get("/v1/jobs/job-k"), "/v1/jobs/{id}", "get", 200);
  EXPECT_EQ(gone.at("state"), "analysing");
  EXPECT_EQ(gone.at("stage"), "analysing attention point 1");
  EXPECT_TRUE(job("job-f").at("learning_alive").get<bool>());

  // A restarted learning resumes the job.
  pub = std::make_unique<StatePublisher>(participant_);
  pub->job("job-k", "analysing", 0.7, "analysing attention point 2");
  ASSERT_TRUE(eventually([&] { return job("job-k").value("progress", 0.0) > 0.65; }, kGuard));
  EXPECT_TRUE(job("job-k").at("learning_alive").get<bool>());
}

TEST_F(GatewayTest, ServedReportCarriesThePlansOfItsModel) {
  const fs::path job = jobs_dir_ / "job-p";
  fs::create_directories(job);
  std::ofstream(job / "report.html") << "<html><body><h1>Job job-p</h1></body></html>";
  StatePublisher pub(participant_);
  pub.job("job-p", "succeeded", 1.0, "stored", "model-p", 2);
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/v1/jobs/job-p");
        return r && r->status == 200 && json::parse(r->body).at("model").is_object();
      },
      kGuard));
  auto res = get("/v1/jobs/job-p/report/");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_NE(res->body.find("Plans made from this task</h2>\n<p>None yet"), std::string::npos)
      << res->body;

  const json plan = {{"model", {{"id", "model-p"}, {"version", 2}, {"name", "pour"}}},
                     {"scene_source", "request"},
                     {"complete", true},
                     {"fallbacks", {"dropped hand: out of reach"}},
                     {"binding", json::array()},
                     {"actions", json::array()},
                     {"execution", nullptr}};
  pub.plan("plan-p1", plan);
  json other = plan;
  other["model"]["version"] = 1;
  pub.plan("plan-old", other);
  ASSERT_TRUE(eventually(
      [&] {
        auto r = get("/v1/plans/plan-old");
        return r && r->status == 200 && get("/v1/plans/plan-p1")->status == 200;
      },
      kGuard));
  res = get("/v1/jobs/job-p/report/");
  ASSERT_TRUE(res);
  EXPECT_NE(res->body.find("href='/v1/plans/plan-p1'"), std::string::npos) << res->body;
  EXPECT_NE(res->body.find("dropped hand: out of reach"), std::string::npos);
  EXPECT_EQ(res->body.find("plan-old"), std::string::npos)
      << "a plan of another version is not this job's";
  EXPECT_EQ(res->body.rfind("</body></html>"), res->body.size() - 14)
      << "the section goes inside the page";
}

TEST_F(GatewayTest, ReportIsServedWithoutPathTraversal) {
  const fs::path job = jobs_dir_ / "job-r";
  fs::create_directories(job / "ap-0");
  std::ofstream(job / "report.html") << "<html><img src=\"ap-0/frame.png\"></html>";
  const std::string png = std::string("\x89PNG\r\n\x1a\n", 8) + std::string(100, '\x01');
  std::ofstream(job / "ap-0" / "frame.png", std::ios::binary) << png;
  std::ofstream(jobs_dir_ / "secret.txt") << "not for you";
  std::ofstream(dir_ / "outside.txt") << "not for you either";
  fs::create_symlink(dir_ / "outside.txt", job / "leak.txt");

  auto res = get("/v1/jobs/job-r/report");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 301);
  EXPECT_EQ(res->get_header_value("Location"), "/v1/jobs/job-r/report/");
  res = get("/v1/jobs/job-r/report/");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(res->body, file_text(job / "report.html"));
  res = get("/v1/jobs/job-r/report/ap-0/frame.png");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(res->body, png);
  for (const std::string bad :
       {"/v1/jobs/job-r/report/%2e%2e/secret.txt", "/v1/jobs/job-r/report/..%2fsecret.txt",
        "/v1/jobs/job-r/report/../secret.txt", "/v1/jobs/job-r/report/leak.txt",
        "/v1/jobs/job-r/report/.hidden", "/v1/jobs/job-r/report/ap-0/missing.png",
        "/v1/jobs/job-r/report/%2fetc%2fpasswd"}) {
    res = get(bad);
    ASSERT_TRUE(res) << bad;
    EXPECT_EQ(res->status, 404) << bad << ": " << res->body;
    EXPECT_EQ(res->body.find("not for you"), std::string::npos) << bad;
  }
  res = get("/v1/jobs/..%2f..%2fetc/report/passwd");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404) << res->body;
  expect_error(get("/v1/jobs/job..r/report/"), "/v1/jobs/{id}/report/{path}", "get", 404,
               "not_found", "id");
  expect_error(get("/v1/jobs/job-none/report/"), "/v1/jobs/{id}/report/{path}", "get", 404,
               "not_found", "id");
  expect_error(get("/v1/jobs/job-r/report/", ""), "/v1/jobs/{id}/report/{path}", "get", 401,
               "unauthorized", "Authorization");
}

}  // namespace
}  // namespace pbd::test
