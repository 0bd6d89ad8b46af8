// End to end: the five real services on DDS inside one network namespace
// (the robot's machine), pbdctl and curl inside another joined to it by a
// veth pair (a lab machine), talking to the gateway's address on that link
// only. Both bundled demonstrations are learned and checked against the
// truth their manifests carry; the learned pour is planned in a new scene
// from the other machine, with its fallbacks; a service killed with SIGKILL
// in the middle of a job; bad uploads refused with nothing stored.
//
// Needs root for the namespaces (CI runs as root); PBD_SKIP_NETNS=1 skips
// it on a machine without them, on purpose.

#include <signal.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "netns.hpp"
#include "pbd/store/model_store.hpp"
#include "process.hpp"
#include "test_env.hpp"

namespace pbd::test {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
constexpr auto kGuard = 240s;  // hang guard only
const std::string kToken = "e2e-test-token-0123456789abcdef";
const std::vector<std::string> kServices = {"perception", "learning", "motion", "devices",
                                            "gateway"};

std::string data(const std::string& rel) { return std::string(PBD_DATA_DIR) + "/" + rel; }

struct CmdResult {
  int code = -1;
  std::string out, err;
  /// stdout as JSON, or, when it holds several documents one a line (pbdctl
  /// --json following a job), the last one.
  [[nodiscard]] json last_json() const {
    json whole = json::parse(out, nullptr, false);
    if (!whole.is_discarded()) return whole;
    std::istringstream in(out);
    std::string line, last;
    while (std::getline(in, line)) {
      if (!line.empty()) last = line;
    }
    return json::parse(last, nullptr, false);
  }
  /// What follows the last newline of stdout (curl's status code, see curl()).
  [[nodiscard]] std::string last_line() const {
    const auto nl = out.rfind('\n');
    return nl == std::string::npos ? std::string() : out.substr(nl + 1);
  }
};

class EndToEnd : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const char* skip = std::getenv("PBD_SKIP_NETNS");
        skip != nullptr && std::string(skip) == "1") {
      GTEST_SKIP() << "PBD_SKIP_NETNS=1";
    }
    std::string why;
    auto created = NamespacePair::create("e2e", why);
    if (created) ns_.emplace(std::move(*created));
    ASSERT_TRUE(ns_) << why << " (set PBD_SKIP_NETNS=1 to skip this test on purpose)";
    dir_ = std::filesystem::temp_directory_path() / ("pbd-e2e-" + std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_ / "jobs");
    std::ofstream(dir_ / "tokens") << kToken << " read,submit\n";
    for (const auto& s : kServices) start(s);
    ASSERT_TRUE(eventually([&] { return ctl({"health"}).code == 0; }, kGuard))
        << ctl({"health"}).out;
  }
  void TearDown() override {
    for (auto& [name, p] : procs_) p->signal(SIGTERM);
    for (auto& [name, p] : procs_) {
      const auto code = p->wait(30s);
      EXPECT_EQ(code, 0) << "pbd-" << name << " did not stop cleanly: " << p->err();
    }
    procs_.clear();
    std::filesystem::remove_all(dir_);
  }

  void start(const std::string& service) {
    procs_.erase(service);
    const std::map<std::string, std::string> env = {
        {"PBD_STORE_URL", "sqlite:" + (dir_ / "models.db").string()},
        {"PBD_JOBS_DIR", (dir_ / "jobs").string()},
        {"PBD_GATEWAY_LISTEN_ADDRESS", ns_->server_address()},
        {"PBD_GATEWAY_LISTEN_PORT", "8080"},
        {"PBD_GATEWAY_TOKEN_FILE", (dir_ / "tokens").string()},
        {"PBD_GATEWAY_UPLOAD_LIMIT_BYTES", std::to_string(40 << 20)},
        {"PBD_PERCEPTION_OCTOMAP_PATH", (dir_ / "octomap.bt").string()},
    };
    procs_.emplace(service,
                   std::make_unique<Process>(
                       service, ns_->in_server({std::string(PBD_BIN_DIR) + "/pbd-" + service}), env,
                       log_dir()));
  }
  Process& proc(const std::string& s) { return *procs_.at(s); }

  // pbdctl on the client machine.
  CmdResult ctl(std::vector<std::string> args, bool json_out = true) {
    std::vector<std::string> argv = {std::string(PBD_BIN_DIR) + "/pbdctl", "--gateway", url(),
                                     "--token", kToken};
    if (json_out) argv.push_back("--json");
    argv.insert(argv.end(), args.begin(), args.end());
    return run("pbdctl", argv);
  }
  // curl on the client machine: the status code on the last line of stdout.
  CmdResult curl(std::vector<std::string> args) {
    std::vector<std::string> argv = {
        "/usr/bin/curl", "-sS", "-H", "Authorization: Bearer " + kToken, "-w", "\n%{http_code}"};
    argv.insert(argv.end(), args.begin(), args.end());
    return run("curl", argv);
  }
  CmdResult run(const std::string& tag, const std::vector<std::string>& argv) {
    Process p(tag + "-" + std::to_string(++runs_), ns_->in_client(argv), {}, log_dir());
    CmdResult r;
    r.code = p.wait(kGuard).value_or(-1);
    r.out = p.out();
    r.err = p.err();
    return r;
  }
  std::string url() const { return "http://" + ns_->server_address() + ":8080"; }
  // POST /v1/demonstrations of a tar file with curl; returns the HTTP status and the body in
  // `body`.
  std::string upload(const std::filesystem::path& tar, std::string& body) {
    std::string data = "@";
    data += tar.string();
    std::string target = url();
    target += "/v1/demonstrations";
    const CmdResult r = curl(
        {"-X", "POST", "-H", "Content-Type: application/x-tar", "--data-binary", data, target});
    const auto nl = r.out.rfind('\n');
    body = nl == std::string::npos ? r.out : r.out.substr(0, nl);
    return r.last_line();
  }

  std::optional<NamespacePair> ns_;
  std::filesystem::path dir_;
  std::map<std::string, std::unique_ptr<Process>> procs_;
  int runs_ = 0;
};

json manifest_truth(const std::string& bundle) {
  std::ifstream f(data("bundles/" + bundle + "/manifest.json"));
  return json::parse(f).at("truth");
}

std::string label_of(const json& model, const json& id) {
  if (id.is_null()) return "";
  for (const auto& o : model.at("objects")) {
    if (o.at("id") == id) return o.at("label");
  }
  return "?";
}

// The learned model's abstraction against the truth in the manifest, step
// by step in order: the kind, the relation, the glove's grasp symbol and
// the robot grasp recognised from the fingertip tracker (the truth's
// tracker_grasps for the step's object: Table I's wrap, precision, sphere)
// must be the truth's; an object or reference label must be the truth's or
// "unknown" (recognition may be unsure, never wrong). Returns how many steps
// have every label right.
int expect_steps_as_in_truth(const json& model, const json& truth) {
  const auto& steps = model.at("steps");
  const auto& expected = truth.at("expected");
  std::map<std::string, std::string> robot_grasp;  // object label -> robot grasp
  for (const auto& g : truth.at("tracker_grasps"))
    robot_grasp[g.at("object")] = g.at("robot_grasp");
  EXPECT_EQ(steps.size(), expected.size()) << steps.dump(1);
  int right = 0;
  for (std::size_t i = 0; i < std::min(steps.size(), expected.size()); ++i) {
    const auto& s = steps[i];
    const auto& e = expected[i];
    EXPECT_EQ(s.at("kind"), e.at("kind")) << i;
    EXPECT_EQ(s.at("relation").at("kind"), e.at("relation")) << i;
    if (!e.at("grasp").is_null()) {
      EXPECT_EQ(s.at("grasp_symbol"), e.at("grasp")) << i;
    }
    const auto want = robot_grasp.find(e.at("object").get<std::string>());
    if (want != robot_grasp.end()) {
      EXPECT_EQ(s.value("grasp", json()), want->second)
          << i << ": the robot grasp of the " << want->first;
    } else {
      ADD_FAILURE() << i << ": the truth has no tracker grasp of the " << e.at("object");
    }
    const std::string object = label_of(model, s.at("object"));
    const std::string reference = label_of(model, s.at("relation").at("reference"));
    EXPECT_TRUE(object == e.at("object") || object == "unknown")
        << i << ": " << object << " for " << e.dump();
    EXPECT_TRUE(reference == e.at("reference") || reference == "unknown")
        << i << ": " << reference << " for " << e.dump();
    right += object == e.at("object") && reference == e.at("reference") ? 1 : 0;
  }
  return right;
}

TEST_F(EndToEnd, BothBundledDemonstrationsAreLearnedAndThePourIsPlannedFromAnotherMachine) {
  std::string pour_job;
  for (const std::string bundle : {"pour", "table-setting"}) {
    const CmdResult sub = ctl({"submit", data("bundles/" + bundle)});
    const json job = sub.last_json();
    ASSERT_EQ(sub.code, 0) << sub.out << sub.err;
    ASSERT_EQ(job.at("state"), "succeeded") << job.dump(2);
    const std::string id = job.at("model").at("id");
    const CmdResult show = ctl({"models", "show", id});
    ASSERT_EQ(show.code, 0) << show.err;
    const json model = show.last_json();
    // Every object labelled as the truth or "unknown", and both wholly
    // right: the table setting's rice packet, cut short by the wide
    // camera's right border, was "unknown" until its template was started
    // flush with the region's sides (perception's shape_matches(); the
    // perception attention test's LabelsTheTableSettingBundlesObjects).
    const json truth = manifest_truth(bundle);
    std::multiset<std::string> truth_labels;
    for (const auto& o : truth.at("objects")) truth_labels.insert(o.at("label").get<std::string>());
    int unsure = 0;
    for (const auto& o : model.at("objects")) {
      const std::string label = o.at("label");
      if (label == "unknown") {
        ++unsure;
      } else {
        EXPECT_EQ(truth_labels.count(label), 1u)
            << bundle << ": " << label << " is not in the demonstration";
      }
    }
    EXPECT_EQ(model.at("objects").size(), truth_labels.size()) << bundle;
    const int right = expect_steps_as_in_truth(model, truth);
    const int allowed = 0;
    EXPECT_LE(unsure, allowed) << bundle;
    EXPECT_GE(right, static_cast<int>(truth_labels.size()) - allowed) << bundle;
    std::printf("%s: %d of %zu objects recognised, %d of %zu steps with every label right\n",
                bundle.c_str(), static_cast<int>(truth_labels.size()) - unsure, truth_labels.size(),
                right, truth.at("expected").size());
    // The report and its pictures are served.
    const CmdResult report =
        curl({url() + "/v1/jobs/" + job.at("id").get<std::string>() + "/report/"});
    EXPECT_NE(report.out.find("<h2>The task</h2>"), std::string::npos) << report.out.substr(0, 400);
    EXPECT_NE(report.out.find("ap-0/octomap.png"), std::string::npos)
        << "the octomap at the first AP";
    EXPECT_EQ(
        curl({url() + "/v1/jobs/" + job.at("id").get<std::string>() + "/report/ap-0/octomap.png"})
            .last_line(),
        "200");
    if (bundle == "pour") pour_job = job.at("id");
  }

  // A task from the other machine: the learned pour in a new scene.
  const CmdResult task =
      ctl({"task", "run", "--model", "pour", "--scene", data("scenes/pour-new-scene.json")});
  ASSERT_EQ(task.code, 0) << task.out << task.err;
  const json plan = task.last_json();
  const json& p = plan.contains("plan") ? plan.at("plan") : plan;
  EXPECT_TRUE(p.at("complete").get<bool>()) << p.at("fallbacks").dump(1);
  bool hand_dropped = false;
  for (const auto& f : p.at("fallbacks"))
    hand_dropped = hand_dropped || f.get<std::string>().find("dropped hand") != std::string::npos;
  EXPECT_TRUE(hand_dropped) << p.at("fallbacks").dump(1);
  EXPECT_TRUE(p.at("execution").at("goal_reached").get<bool>());
  // The pour's report now shows that plan with its fallbacks.
  const CmdResult report = curl({url() + "/v1/jobs/" + pour_job + "/report/"});
  EXPECT_NE(report.out.find("href='/v1/plans/" + p.at("plan_id").get<std::string>() + "'"),
            std::string::npos);
  EXPECT_NE(report.out.find("dropped hand"), std::string::npos);
}

TEST_F(EndToEnd, AServiceKilledInTheMiddleOfAJob) {
  // pbd-learning killed while it plays the pour (real time, 10.5 s): the
  // restarted one runs the job again to the end.
  CmdResult sub = ctl({"submit", "--no-wait", "--rate", "1", data("bundles/pour")});
  ASSERT_EQ(sub.code, 0) << sub.out << sub.err;
  const std::string job = sub.last_json().at("id");
  ASSERT_TRUE(eventually(
      [&] {
        return ctl({"jobs", "show", job}).last_json().value("state", "") == "playing";
      },
      kGuard));
  std::this_thread::sleep_for(
      2s);  // into the stream (not a timing assertion: any moment of playing will do)
  proc("learning").signal(SIGKILL);
  proc("learning").wait(kGuard);
  // The gateway keeps answering meanwhile, and shows that nobody runs the job.
  EXPECT_EQ(ctl({"models", "list"}).code, 0);
  EXPECT_TRUE(eventually(
      [&] {
        return !ctl({"jobs", "show", job}).last_json().value("learning_alive", true);
      },
      kGuard));
  EXPECT_NE(ctl({"jobs", "show", job}, false).out.find("learning  not running"), std::string::npos);
  start("learning");
  json last;
  ASSERT_TRUE(eventually(
      [&] {
        last = ctl({"jobs", "show", job}).last_json();
        const std::string st = last.value("state", "");
        return st == "succeeded" || st == "failed";
      },
      kGuard))
      << last.dump(2);
  EXPECT_EQ(last.at("state"), "succeeded") << last.dump(2);

  // pbd-perception killed during a job: the job fails saying so, or completes.
  sub = ctl({"submit", "--no-wait", "--rate", "1", data("bundles/pour")});
  ASSERT_EQ(sub.code, 0) << sub.out << sub.err;
  const std::string job2 = sub.last_json().at("id");
  ASSERT_TRUE(eventually(
      [&] {
        return ctl({"jobs", "show", job2}).last_json().value("state", "") == "playing";
      },
      kGuard));
  proc("perception").signal(SIGKILL);
  proc("perception").wait(kGuard);
  ASSERT_TRUE(eventually(
      [&] {
        last = ctl({"jobs", "show", job2}).last_json();
        const std::string st = last.value("state", "");
        return st == "succeeded" || st == "failed";
      },
      kGuard))
      << last.dump(2);
  if (last.at("state") == "failed") {
    EXPECT_NE(last.at("message").get<std::string>().find("pbd-perception"), std::string::npos)
        << last.dump(2);
  }
  start("perception");
  EXPECT_TRUE(eventually([&] { return ctl({"health"}).code == 0; }, kGuard));

  // The store passes its integrity check (opening checks it) and holds what the jobs stored.
  auto store = store::open_store("sqlite:" + (dir_ / "models.db").string());
  EXPECT_FALSE(store->list().empty());
  EXPECT_EQ(ctl({"models", "show", "pour"}).code, 0);
}

TEST_F(EndToEnd, BadUploadsAreRefusedAndNothingIsStored) {
  const auto tar = dir_ / "pour.tar";
  ASSERT_EQ(std::system(("tar -C " + data("bundles/pour") + " -cf " + tar.string() + " .").c_str()),
            0);
  const auto size = std::filesystem::file_size(tar);
  // Truncated.
  std::filesystem::resize_file(tar, size / 2);
  std::string body;
  EXPECT_EQ(upload(tar, body), "400") << body;
  EXPECT_NE(body.find("\"field\""), std::string::npos) << body;
  // An unknown manifest version.
  const auto bad = dir_ / "bad";
  std::filesystem::copy(data("bundles/pour"), bad, std::filesystem::copy_options::recursive);
  {
    std::ifstream in(bad / "manifest.json");
    json m = json::parse(in);
    m["format_version"] = 99;
    std::ofstream(bad / "manifest.json") << m.dump();
  }
  CmdResult r = ctl({"submit", bad.string()});
  EXPECT_NE(r.code, 0);
  EXPECT_NE((r.out + r.err).find("format_version"), std::string::npos) << r.out << r.err;
  // Over the size limit (40 MB here).
  const auto big = dir_ / "big.tar";
  std::ofstream(big, std::ios::binary).seekp((41 << 20) - 1).put('\0');
  EXPECT_EQ(upload(big, body), "413") << body;
  // Nothing stored, no job directory left, every service still up.
  EXPECT_TRUE(store::open_store("sqlite:" + (dir_ / "models.db").string())->list().empty());
  EXPECT_TRUE(std::filesystem::is_empty(dir_ / "jobs"));
  EXPECT_EQ(ctl({"health"}).code, 0);
}

}  // namespace
}  // namespace pbd::test
