// Integration: `pbd-<service> --health-check`, the probe the containers'
// health checks and Kubernetes probes run (deploy/README.md), against the
// real service processes on the test's DDS domain; and the one-line startup
// failure of a service whose PostgreSQL store does not answer; and the
// unicast DDS configuration of deploy/dds/ between two "hosts" (network
// namespaces joined by a veth pair, no multicast between them).

#include <signal.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <sstream>
#include <string>

#include "netns.hpp"
#include "process.hpp"
#include "test_env.hpp"

namespace pbd::test {
namespace {

using namespace std::chrono_literals;
constexpr auto kGuard = 30s;  // hang guard only

std::string binary(const std::string& service) {
  return std::string(PBD_BIN_DIR) + "/pbd-" + service;
}

struct ProbeRun {
  int code;
  std::string out;
  std::string err;
};

ProbeRun health_check(const std::string& service, const std::string& tag,
                      const std::string& timeout_s = "3") {
  Process p("check-" + service + "-" + tag,
            {binary(service), "--health-check", "--health-timeout", timeout_s}, {}, log_dir());
  const auto code = p.wait(kGuard);
  return {code.value_or(-1), p.out(), p.err()};
}

std::size_t lines(const std::string& s) {
  return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n'));
}

TEST(HealthCheck, NoServiceIsExitOneWithOneLine) {
  const ProbeRun r = health_check("motion", "absent", "1");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(lines(r.out), 1u) << r.out;
  EXPECT_NE(r.out.find("pbd-motion: no motion service answers on DDS domain"), std::string::npos)
      << r.out;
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
  // Every service that uses the store opens it at start.
  for (const std::string service : {"learning", "motion", "gateway"}) {
    SCOPED_TRACE(service);
    Process p(service, {binary(service)},
              {{"PBD_STORE_URL", "postgresql:host=127.0.0.1 port=" + std::to_string(closed) +
                                     " dbname=pbd connect_timeout=2"},
               {"PBD_GATEWAY_LISTEN_PORT", std::to_string(free_port())}},
              log_dir());
    ASSERT_EQ(p.wait(kGuard), 4);
    const std::string err = p.err();
    EXPECT_EQ(lines(err), 1u) << err;  // libpq's message spans two lines: joined
    EXPECT_NE(err.find("cannot open the model store (store.url)"), std::string::npos) << err;
    EXPECT_NE(err.find("port=" + std::to_string(closed)), std::string::npos) << err;
    EXPECT_EQ(p.out().find("ready on DDS domain"), std::string::npos);
  }
}

/// The interface of `ns` that holds `address` ("" if none): what
/// PBD_DDS_INTERFACE names on that host.
std::string interface_with(const std::string& ns, const std::string& address) {
  const std::string cmd = "ip netns exec " + ns + " ip -o -4 addr show";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  if (!pipe) return "";
  char line[512];
  while (std::fgets(line, sizeof line, pipe.get()) != nullptr) {
    std::istringstream in(line);
    std::string index, name, family, cidr;
    in >> index >> name >> family >> cidr;
    if (cidr.rfind(address + "/", 0) == 0) return name;
  }
  return "";
}

TEST(UnicastDds, ServiceOnOneHostIsSeenFromTheOtherThroughThePeerList) {
  std::string why_not;
  auto hosts = NamespacePair::create("uni", why_not);
  if (!hosts) GTEST_SKIP() << why_not;
  const std::string server_if = interface_with(hosts->server_namespace(), hosts->server_address());
  const std::string client_if = interface_with(hosts->client_namespace(), hosts->client_address());
  ASSERT_FALSE(server_if.empty());
  ASSERT_FALSE(client_if.empty());
  const std::string xml =
      "file://" + std::string(PBD_SOURCE_DIR) + "/deploy/dds/cyclonedds-unicast.xml";
  // The server lists only itself: what the client finds, it finds through
  // its own peer list.
  const auto env = [&](const std::string& iface, const std::string& peer2) {
    return std::map<std::string, std::string>{{"CYCLONEDDS_URI", xml},
                                              {"PBD_DDS_INTERFACE", iface},
                                              {"PBD_DDS_PEER_1", hosts->server_address()},
                                              {"PBD_DDS_PEER_2", peer2}};
  };
  Process motion("motion", hosts->in_server({binary("motion")}),
                 env(server_if, hosts->server_address()), log_dir());
  const auto probe = [&](const std::string& tag, const std::map<std::string, std::string>& e) {
    Process p("check-" + tag,
              hosts->in_client({binary("motion"), "--health-check", "--health-timeout", "2"}), e,
              log_dir());
    const auto code = p.wait(kGuard);
    return ProbeRun{code.value_or(-1), p.out(), p.err()};
  };
  // Without the other host in its peer list (and no multicast) the client
  // finds nothing: the peer list is what carries discovery. First, before
  // the server has learnt of any client.
  auto alone = env(client_if, hosts->client_address());
  alone["PBD_DDS_PEER_1"] = hosts->client_address();
  // The service is up before the probe asks.
  ASSERT_TRUE(eventually(
      [&] { return motion.err().find("ready on DDS domain") != std::string::npos; }, kGuard));
  const ProbeRun lonely = probe("no-peer", alone);
  EXPECT_EQ(lonely.code, 1) << lonely.out;
  ProbeRun r{};
  ASSERT_TRUE(eventually(
      [&] { return (r = probe("peers", env(client_if, hosts->client_address()))).code == 0; },
      kGuard))
      << r.out << r.err << motion.err();
  EXPECT_EQ(r.out, "pbd-motion: ready\n");
}

}  // namespace
}  // namespace pbd::test
