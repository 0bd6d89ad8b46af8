#pragma once

// Test support: a temporary PostgreSQL cluster of Debian's postgresql
// package, started for one test program and removed after it. initdb into a
// fresh directory under /tmp, postgres on 127.0.0.1 at a free port (TCP only,
// no Unix socket, fsync off), stopped with pg_ctl at the end. PostgreSQL
// refuses to run as root: as root (CI), every server command runs as the
// `postgres` user (runuser), and the directory is given to that user. No
// system service is needed or touched.

#include <filesystem>
#include <memory>
#include <string>

namespace pbd::test {

/// Directory of the server binaries (initdb, pg_ctl, postgres): $PBD_PG_BIN
/// if set, else the newest /usr/lib/postgresql/<major>/bin that has initdb;
/// empty when there is none.
std::filesystem::path postgres_bin_dir();

class PostgresServer {
 public:
  /// Starts a cluster. Throws std::runtime_error with the server's log when
  /// it cannot (the binaries' absence is for the caller to check first).
  explicit PostgresServer(const std::filesystem::path& bin_dir);
  ~PostgresServer();
  PostgresServer(const PostgresServer&) = delete;
  PostgresServer& operator=(const PostgresServer&) = delete;

  [[nodiscard]] int port() const noexcept { return port_; }
  /// libpq connection string for database `db` as the superuser.
  [[nodiscard]] std::string connection(const std::string& db) const;
  /// Creates a new empty database and returns its connection string.
  std::string create_database();
  /// Runs one SQL statement on the database of `connection`.
  static void execute(const std::string& connection, const std::string& sql);

 private:
  std::string run_as_prefix() const;
  std::filesystem::path bin_;
  std::filesystem::path dir_;
  int port_ = 0;
  int databases_ = 0;
  bool started_ = false;
};

}  // namespace pbd::test
