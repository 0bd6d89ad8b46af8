// Integration: `pbd-<service> --health-check`, the probe the containers'
// health checks and Kubernetes probes run (deploy/README.md), against the
// real service processes on the test's DDS domain; and the one-line startup
// failure of a service whose PostgreSQL store does not answer.

#include <signal.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "process.hpp"

namespace pbd::test {
namespace {

using namespace std::chrono_literals;
constexpr auto kGuard = 30s;  // hang guard only

std::filesystem::path log_dir() {
  return std::filesystem::path(PBD_TEST_LOG_DIR) /
         ::testing::UnitTest::GetInstance()->current_test_info()->name();
}

std::string binary(const std::string& service) { return std::string(PBD_BIN_DIR) + "/pbd-" + service; }

struct ProbeRun {
  int code;
  std::string out;
  std::string err;
};

ProbeRun health_check(const std::string& service, const std::string& tag, const std::string& timeout_s = "3") {
  Process p("check-" + service + "-" + tag, {binary(service), "--health-check", "--health-timeout", timeout_s},
            {}, log_dir());
  const auto code = p.wait(kGuard);
  return {code.value_or(-1), p.out(), p.err()};
}

std::size_t lines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

TEST(HealthCheck, NoServiceIsExitOneWithOneLine) {
  const ProbeRun r = health_check("motion", "absent", "1");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(lines(r.out), 1u) << r.out;
  EXPECT_NE(r.out.find("pbd-motion: no motion service answers on DDS domain"), std::string::npos) << r.out;
}

TEST(HealthCheck, RunningServiceIsReadyAndOnlyThatService) {
  Process motion("motion", {binary("motion")}, {}, log_dir());
  ProbeRun r{};
  ASSERT_TRUE(eventually([&] { return (r = health_check("motion", "running")).code == 0; }, kGuard))
      << r.out << r.err;
  EXPECT_EQ(r.out, "pbd-motion: ready\n");
  // The probe asks the service it is named after, not any pbd process.
  const ProbeRun other = health_check("devices", "other", "1");
  EXPECT_EQ(other.code, 1) << other.out;
  EXPECT_NE(other.out.find("no devices service"), std::string::npos) << other.out;

  motion.signal(SIGTERM);
  ASSERT_EQ(motion.wait(kGuard), 0);
  const ProbeRun gone = health_check("motion", "stopped", "1");
  EXPECT_EQ(gone.code, 1) << gone.out;
}

TEST(HealthCheck, UnreachablePostgresStoreIsOneLineAndExitFour) {
  const int closed = free_port();  // nothing listens: connection refused
  Process learning("learning", {binary("learning")},
                   {{"PBD_STORE_URL", "postgresql:host=127.0.0.1 port=" + std::to_string(closed) +
                                          " dbname=pbd connect_timeout=2"}},
                   log_dir());
  ASSERT_EQ(learning.wait(kGuard), 4);
  const std::string err = learning.err();
  EXPECT_EQ(lines(err), 1u) << err;  // libpq's message spans two lines: joined
  EXPECT_NE(err.find("cannot open the model store (store.url)"), std::string::npos) << err;
  EXPECT_NE(err.find("port=" + std::to_string(closed)), std::string::npos) << err;
  EXPECT_EQ(learning.out().find("ready on DDS domain"), std::string::npos);
}

}  // namespace
}  // namespace pbd::test
