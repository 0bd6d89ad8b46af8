#include "process.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <tuple>

extern char** environ;

namespace pbd::test {

Process::Process(const std::string& name, const std::vector<std::string>& argv,
                 const std::map<std::string, std::string>& env,
                 const std::filesystem::path& log_dir)
    : out_path_(log_dir / (name + ".out")), err_path_(log_dir / (name + ".err")) {
  std::filesystem::create_directories(log_dir);
  std::map<std::string, std::string> merged;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string kv = *e;
    const auto eq = kv.find('=');
    if (eq != std::string::npos) merged[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  for (const auto& [k, v] : env) merged[k] = v;
  std::vector<std::string> env_strings;
  for (const auto& [k, v] : merged) env_strings.push_back(k + "=" + v);
  std::vector<char*> envp;
  for (auto& s : env_strings) envp.push_back(s.data());
  envp.push_back(nullptr);
  std::vector<std::string> args = argv;
  std::vector<char*> argp;
  for (auto& s : args) argp.push_back(s.data());
  argp.push_back(nullptr);

  const std::string out_path = out_path_.string();
  const std::string err_path = err_path_.string();
  // fork + exec rather than posix_spawn, for PR_SET_PDEATHSIG: a test binary
  // that crashes, or that ctest kills at its timeout (SIGKILL: no destructor
  // runs), takes its services with it instead of leaving them on the DDS
  // domain. The child runs only async-signal-safe calls until execve. A
  // close-on-exec pipe carries execve's errno back, so a binary that cannot
  // start still throws here. (The signal follows the forking thread's exit:
  // start processes from a thread that outlives them, as the tests do from
  // the main thread.)
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0)
    throw std::runtime_error(std::string("pipe2: ") + std::strerror(errno));
  const pid_t parent = getpid();
  pid_ = fork();
  if (pid_ < 0) {
    const int e = errno;
    close(fds[0]), close(fds[1]);
    throw std::runtime_error("fork " + argv[0] + ": " + std::strerror(e));
  }
  if (pid_ == 0) {
    auto fail = [&](int e) {
      const ssize_t w = write(fds[1], &e, sizeof e);
      (void)w;
      _exit(127);
    };
    if (prctl(PR_SET_PDEATHSIG, SIGKILL) != 0) fail(errno);
    if (getppid() != parent) _exit(127);  // the test died before prctl
    // The test runner may block signals; children must start with none
    // blocked and default dispositions so that SIGTERM reaches their own handling.
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    for (int sig = 1; sig < NSIG; ++sig) {
      if (sig != SIGKILL && sig != SIGSTOP) ::signal(sig, SIG_DFL);
    }
    const int in = open("/dev/null", O_RDONLY),
              out = open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644),
              err = open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in < 0 || out < 0 || err < 0 || dup2(in, 0) < 0 || dup2(out, 1) < 0 || dup2(err, 2) < 0)
      fail(errno);
    execve(argp[0], argp.data(), envp.data());
    fail(errno);
  }
  close(fds[1]);
  int child_errno = 0;
  ssize_t n;
  do {
    n = read(fds[0], &child_errno, sizeof child_errno);
  } while (n < 0 && errno == EINTR);
  close(fds[0]);
  if (n > 0) {
    int st = 0;
    waitpid(pid_, &st, 0);
    pid_ = -1;
    throw std::runtime_error("exec " + argv[0] + ": " + std::strerror(child_errno));
  }
}

Process::Process(Process&& other) noexcept
    : pid_(other.pid_),
      out_path_(std::move(other.out_path_)),
      err_path_(std::move(other.err_path_)),
      status_(other.status_) {
  other.pid_ = -1;
}

Process::~Process() {
  if (pid_ > 0 && !status_) {
    ::kill(pid_, SIGKILL);
    int st = 0;
    waitpid(pid_, &st, 0);
  }
}

void Process::signal(int sig) const { ::kill(pid_, sig); }

std::optional<int> Process::wait(std::chrono::milliseconds timeout) {
  if (status_) return status_;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    int st = 0;
    const pid_t r = waitpid(pid_, &st, WNOHANG);
    if (r == pid_) {
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      return status_;
    }
    if (std::chrono::steady_clock::now() >= deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

namespace {
std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

std::string Process::err() const { return slurp(err_path_); }
std::string Process::out() const { return slurp(out_path_); }

namespace {
// Binds a TCP socket to 127.0.0.1 on an ephemeral port; returns fd and port.
std::pair<int, int> bind_loopback() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  if (fd < 0 || bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    if (fd >= 0) close(fd);
    throw std::runtime_error("bind to a free loopback port failed");
  }
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  return {fd, ntohs(addr.sin_port)};
}
}  // namespace

int free_port() {
  const auto [fd, port] = bind_loopback();
  close(fd);
  return port;
}

ListeningSocket::ListeningSocket() {
  std::tie(fd_, port_) = bind_loopback();
  if (listen(fd_, 1) != 0) {
    close(fd_);
    throw std::runtime_error("listen failed");
  }
}

ListeningSocket::~ListeningSocket() { close(fd_); }

}  // namespace pbd::test
