#include "postgres_server.hpp"

#include <pwd.h>
#include <signal.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <pqxx/pqxx>

#include "process.hpp"

namespace pbd::test {

namespace {

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

}  // namespace

std::filesystem::path postgres_bin_dir() {
  if (const char* env = std::getenv("PBD_PG_BIN"); env != nullptr && *env != '\0') {
    return std::filesystem::exists(std::filesystem::path(env) / "initdb") ? env : "";
  }
  std::filesystem::path best;
  int best_major = -1;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/usr/lib/postgresql", ec)) {
    const std::string name = e.path().filename().string();
    char* end = nullptr;
    const long major = std::strtol(name.c_str(), &end, 10);
    if (end == name.c_str() || *end != '\0') continue;
    if (std::filesystem::exists(e.path() / "bin" / "initdb") && major > best_major) {
      best_major = static_cast<int>(major);
      best = e.path() / "bin";
    }
  }
  return best;
}

std::string PostgresServer::run_as_prefix() const {
  // postgres will not run as root; as root, run the server tools as `postgres`.
  return geteuid() == 0 ? "runuser -u postgres -- " : "";
}

PostgresServer::PostgresServer(const std::filesystem::path& bin_dir) : bin_(bin_dir) {
  // As root the server runs as `postgres`, which must reach the directory:
  // /tmp rather than a $TMPDIR that may be private to root.
  const std::filesystem::path base =
      geteuid() == 0 ? "/tmp" : std::filesystem::temp_directory_path();
  std::string tmpl = (base / "pbd-pg-XXXXXX").string();
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  if (mkdtemp(buf.data()) == nullptr) throw std::runtime_error("mkdtemp failed for " + tmpl);
  dir_ = buf.data();
  if (geteuid() == 0) {
    const passwd* pw = getpwnam("postgres");
    if (pw == nullptr) {
      throw std::runtime_error(
          "running as root, and there is no 'postgres' user to run the server as");
    }
    if (chown(dir_.c_str(), pw->pw_uid, pw->pw_gid) != 0)
      throw std::runtime_error("chown " + dir_.string());
  }
  const std::string as = "cd / && " + run_as_prefix();
  const auto data = dir_ / "data";
  const auto initdb_log = dir_ / "initdb.log";
  const std::string initdb = as + quote((bin_ / "initdb").string()) + " -D " +
                             quote(data.string()) + " -U postgres -A trust -E UTF8 --no-sync > " +
                             quote(initdb_log.string()) + " 2>&1";
  if (std::system(initdb.c_str()) != 0) {
    throw std::runtime_error("initdb failed: " + read_file(initdb_log));
  }
  // A port can be taken between free_port() and the server's bind: try a few.
  const auto log = dir_ / "server.log";
  for (int attempt = 0; attempt < 5 && !started_; ++attempt) {
    port_ = free_port();
    const std::string options =
        "-c listen_addresses=127.0.0.1 -p " + std::to_string(port_) +
        " -c unix_socket_directories= -c fsync=off -c synchronous_commit=off"
        " -c full_page_writes=off -c max_connections=60";
    const std::string start = as + quote((bin_ / "pg_ctl").string()) + " -D " +
                              quote(data.string()) + " -l " + quote(log.string()) +
                              " -w -t 60 -o " + quote(options) + " start > /dev/null 2>&1";
    started_ = std::system(start.c_str()) == 0;
  }
  if (!started_) {
    const std::string text = read_file(log);
    std::filesystem::remove_all(dir_);
    throw std::runtime_error("postgres did not start: " + text);
  }
}

PostgresServer::~PostgresServer() {
  if (started_) {
    const std::string stop = "cd / && " + run_as_prefix() + quote((bin_ / "pg_ctl").string()) +
                             " -D " + quote((dir_ / "data").string()) +
                             " -m fast -w -t 60 stop > /dev/null 2>&1";
    if (std::system(stop.c_str()) != 0) {
      // Leave nothing running: kill the postmaster by the pid it wrote.
      std::ifstream pid_file(dir_ / "data" / "postmaster.pid");
      long pid = 0;
      if (pid_file >> pid && pid > 0) kill(static_cast<pid_t>(pid), SIGKILL);
    }
  }
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

std::string PostgresServer::connection(const std::string& db) const {
  return "host=127.0.0.1 port=" + std::to_string(port_) + " dbname=" + db +
         " user=postgres connect_timeout=10";
}

std::string PostgresServer::create_database() {
  const std::string name = "pbd_test_" + std::to_string(++databases_);
  pqxx::connection c(connection("postgres"));
  pqxx::nontransaction n(c);
  n.exec0("CREATE DATABASE " + name);
  return connection(name);
}

void PostgresServer::execute(const std::string& connection, const std::string& sql) {
  pqxx::connection c(connection);
  pqxx::nontransaction n(c);
  n.exec(sql);
}

}  // namespace pbd::test
