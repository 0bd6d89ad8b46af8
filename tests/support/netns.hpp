#pragma once

// Test support: two network namespaces joined by a veth pair, standing for
// two machines on one network ("server" runs pbd, "client" talks to its
// gateway). Created with iproute2 (`ip netns`), which needs root; removed
// on destruction. Test-only code.

#include <optional>
#include <string>
#include <vector>

namespace pbd::test {

class NamespacePair {
 public:
  /// Creates namespaces "pbd-<tag>-<pid>-s" and "-c", a veth pair between
  /// them with 10.201.<n>.1/30 (server) and .2/30 (client), and loopback up
  /// in both. nullopt with the reason in `why_not` when that is impossible
  /// (not root, no `ip`, namespaces unsupported).
  static std::optional<NamespacePair> create(const std::string& tag, std::string& why_not);

  NamespacePair(NamespacePair&& other) noexcept;
  NamespacePair& operator=(NamespacePair&&) = delete;
  NamespacePair(const NamespacePair&) = delete;
  NamespacePair& operator=(const NamespacePair&) = delete;
  ~NamespacePair();

  /// `argv` run inside the server namespace (prefixed with `ip netns exec`).
  [[nodiscard]] std::vector<std::string> in_server(const std::vector<std::string>& argv) const;
  /// `argv` run inside the client namespace.
  [[nodiscard]] std::vector<std::string> in_client(const std::vector<std::string>& argv) const;
  /// The server's address on the veth link, e.g. "10.201.7.1".
  [[nodiscard]] const std::string& server_address() const noexcept { return server_ip_; }
  /// The client's address on the veth link.
  [[nodiscard]] const std::string& client_address() const noexcept { return client_ip_; }
  [[nodiscard]] const std::string& server_namespace() const noexcept { return server_; }
  [[nodiscard]] const std::string& client_namespace() const noexcept { return client_; }

 private:
  NamespacePair() = default;
  std::string server_, client_, server_ip_, client_ip_;
};

}  // namespace pbd::test
