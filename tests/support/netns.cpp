#include "netns.hpp"

#include <unistd.h>

#include <cstdlib>
#include <utility>

namespace pbd::test {

namespace {

bool run(const std::string& cmd) { return std::system((cmd + " >/dev/null 2>&1").c_str()) == 0; }

}  // namespace

std::optional<NamespacePair> NamespacePair::create(const std::string& tag, std::string& why_not) {
  if (geteuid() != 0) {
    why_not = "network namespaces need root";
    return std::nullopt;
  }
  if (!run("ip -V")) {
    why_not = "iproute2's `ip` is not installed";
    return std::nullopt;
  }
  const int n = static_cast<int>(getpid() % 250) + 1;
  NamespacePair p;
  const std::string base = "pbd-" + tag + "-" + std::to_string(getpid());
  p.server_ = base + "-s";
  p.client_ = base + "-c";
  p.server_ip_ = "10.201." + std::to_string(n) + ".1";
  p.client_ip_ = "10.201." + std::to_string(n) + ".2";
  // Interface names are limited to 15 characters.
  const std::string vs = "pbds" + std::to_string(getpid() % 100000);
  const std::string vc = "pbdc" + std::to_string(getpid() % 100000);
  const std::string s = "ip netns exec " + p.server_ + " ";
  const std::string c = "ip netns exec " + p.client_ + " ";
  const bool ok = run("ip netns add " + p.server_) && run("ip netns add " + p.client_) &&
                  run("ip link add " + vs + " netns " + p.server_ + " type veth peer name " + vc +
                      " netns " + p.client_) &&
                  run(s + "ip addr add " + p.server_ip_ + "/30 dev " + vs) &&
                  run(c + "ip addr add " + p.client_ip_ + "/30 dev " + vc) &&
                  run(s + "ip link set " + vs + " up") && run(c + "ip link set " + vc + " up") &&
                  run(s + "ip link set lo up") && run(c + "ip link set lo up");
  if (!ok) {
    why_not = "could not set up network namespaces " + p.server_ + " and " + p.client_ +
              " with a veth pair";
    return std::nullopt;  // the destructor of `p` removes what was made
  }
  return p;
}

NamespacePair::NamespacePair(NamespacePair&& other) noexcept
    : server_(std::exchange(other.server_, "")),
      client_(std::exchange(other.client_, "")),
      server_ip_(std::move(other.server_ip_)),
      client_ip_(std::move(other.client_ip_)) {}

NamespacePair::~NamespacePair() {
  // Deleting a namespace deletes its end of the veth, and with it the pair.
  if (!server_.empty()) run("ip netns del " + server_);
  if (!client_.empty()) run("ip netns del " + client_);
}

std::vector<std::string> NamespacePair::in_server(const std::vector<std::string>& argv) const {
  std::vector<std::string> out = {"/usr/sbin/ip", "netns", "exec", server_};
  out.insert(out.end(), argv.begin(), argv.end());
  return out;
}

std::vector<std::string> NamespacePair::in_client(const std::vector<std::string>& argv) const {
  std::vector<std::string> out = {"/usr/sbin/ip", "netns", "exec", client_};
  out.insert(out.end(), argv.begin(), argv.end());
  return out;
}

}  // namespace pbd::test
