// The test support's Process: a binary that cannot start throws, and a
// child does not outlive a test process that dies without running its
// destructors (a crash, or ctest's SIGKILL at a timeout).

#include "process.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <string>
#include <thread>

namespace pbd::test {
namespace {

const std::filesystem::path kLogs = PBD_TEST_LOG_DIR;

// True while `pid` runs (a zombie, killed and not yet reaped, is gone).
bool running(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return false;
  const auto close = line.rfind(')');
  return close != std::string::npos && close + 2 < line.size() && line[close + 2] != 'Z';
}

TEST(Process, ABinaryThatCannotStartThrows) {
  EXPECT_THROW(Process("missing", {"/nonexistent/pbd-none"}, {}, kLogs), std::runtime_error);
}

TEST(Process, RunsAndReportsItsExitCode) {
  Process p("true", {"/bin/sh", "-c", "echo out; echo err >&2; exit 3"}, {}, kLogs);
  EXPECT_EQ(p.wait(std::chrono::seconds(30)), 3);
  EXPECT_EQ(p.out(), "out\n");
  EXPECT_EQ(p.err(), "err\n");
}

// A child of this (single-threaded) test starts a Process and dies with
// _exit, running no destructor: the Process's child is killed with it.
TEST(Process, DiesWithTheTestProcess) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t test_process = fork();
  ASSERT_GE(test_process, 0);
  if (test_process == 0) {
    close(fds[0]);
    Process sleeper("sleeper", {"/bin/sleep", "600"}, {}, kLogs);
    const pid_t pid = sleeper.pid();
    const ssize_t w = write(fds[1], &pid, sizeof pid);
    _exit(w == sizeof pid ? 0 : 1);
  }
  close(fds[1]);
  pid_t sleeper = -1;
  ASSERT_EQ(read(fds[0], &sleeper, sizeof sleeper), static_cast<ssize_t>(sizeof sleeper));
  close(fds[0]);
  int st = 0;
  ASSERT_EQ(waitpid(test_process, &st, 0), test_process);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  // Gone within a hang guard (the kernel kills it as its parent exits; its
  // new parent reaps it).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (running(sleeper) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const bool still = running(sleeper);
  if (still) ::kill(sleeper, SIGKILL);
  EXPECT_FALSE(still) << "the child outlived the test process";
}

}  // namespace
}  // namespace pbd::test
