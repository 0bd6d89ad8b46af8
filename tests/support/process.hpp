#pragma once

// Test support: start real processes, wait for them with a hang guard, pick a
// free loopback port. Test-only code; no production target links it.

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace pbd::test {

/// A child process (fork + exec); killed (SIGKILL) and reaped on
/// destruction if still running, and killed by the kernel when the test
/// process dies (PR_SET_PDEATHSIG). stdout and stderr go to files.
class Process {
 public:
  /// Starts `argv[0]` with `argv`, the current environment plus `env`
  /// overrides, and output in `<log_dir>/<name>.out` / `.err`.
  Process(const std::string& name, const std::vector<std::string>& argv,
          const std::map<std::string, std::string>& env, const std::filesystem::path& log_dir);
  Process(Process&& other) noexcept;
  Process& operator=(Process&&) = delete;
  Process(const Process&) = delete;
  ~Process();

  [[nodiscard]] pid_t pid() const noexcept { return pid_; }
  /// Sends `sig`.
  void signal(int sig) const;
  /// Waits up to `timeout` for the exit; returns the exit code, 128+signal
  /// for a signal, nullopt if still running.
  std::optional<int> wait(std::chrono::milliseconds timeout);
  /// Whole stderr so far.
  [[nodiscard]] std::string err() const;
  /// Whole stdout so far.
  [[nodiscard]] std::string out() const;

 private:
  pid_t pid_ = -1;
  std::filesystem::path out_path_;
  std::filesystem::path err_path_;
  std::optional<int> status_;
};

/// A TCP port on 127.0.0.1 that was free a moment ago.
int free_port();

/// A socket listening on 127.0.0.1 (a port that is really in use).
class ListeningSocket {
 public:
  ListeningSocket();
  ~ListeningSocket();
  ListeningSocket(const ListeningSocket&) = delete;
  ListeningSocket& operator=(const ListeningSocket&) = delete;
  [[nodiscard]] int port() const noexcept { return port_; }

 private:
  int fd_ = -1;
  int port_ = 0;
};

/// Polls `pred` every 50 ms until it is true or `timeout` passes; returns its
/// last value. A hang guard for waiting on other processes, not a timing test.
template <class Pred>
bool eventually(Pred&& pred, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (pred()) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    struct timespec ts {
      0, 50'000'000
    };
    nanosleep(&ts, nullptr);
  }
}

}  // namespace pbd::test
