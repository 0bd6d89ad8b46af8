#pragma once

// What the model-store tests share: one PostgreSQL server for the whole
// test program (started on first use), temporary folders, the store's
// contents as text, and StoreTest, a fresh empty database of either back end.

#include <gtest/gtest.h>

#include <sqlite3.h>
#include <cstdlib>

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>
#include <pqxx/pqxx>

#include "pbd/api/error.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/store/model_store.hpp"
#include "postgres_server.hpp"
#include "process.hpp"
#include "sample_models.hpp"

namespace pbd::store::testing {

using nlohmann::json;
using test::sample_model;

inline std::string no_postgres_message() {
  return "PostgreSQL server binaries not found (no /usr/lib/postgresql/<major>/bin/initdb, "
         "PBD_PG_BIN unset)";
}

// Skips (PBD_SKIP_POSTGRES=1) or fails the current test when PostgreSQL is
// missing; see Postgres::skip_reason().
#define PBD_REQUIRE_POSTGRES(reason)                                                  \
  do {                                                                                \
    if (!(reason).empty()) {                                                          \
      const char* allow = std::getenv("PBD_SKIP_POSTGRES");                           \
      if (allow != nullptr && std::string(allow) == "1") GTEST_SKIP() << (reason);    \
      FAIL() << (reason) << "; set PBD_SKIP_POSTGRES=1 to skip the PostgreSQL tests"; \
    }                                                                                 \
  } while (false)

// One PostgreSQL server for the whole program, started on first use.
class Postgres {
 public:
  static Postgres& instance() {
    static Postgres p;
    return p;
  }
  /// Empty when the server can be used. The README's test command installs
  /// PostgreSQL, so absent binaries mean a broken set-up: the tests fail,
  /// unless PBD_SKIP_POSTGRES=1 says that this machine has no PostgreSQL on
  /// purpose (then they skip).
  [[nodiscard]] const std::string& skip_reason() const { return skip_; }
  test::PostgresServer& server() { return *server_; }

 private:
  Postgres() {
    const auto bin = test::postgres_bin_dir();
    if (bin.empty()) {
      skip_ = no_postgres_message();
      return;
    }
    server_ =
        std::make_unique<test::PostgresServer>(bin);  // throws with the server log if it fails
  }
  std::string skip_;
  std::unique_ptr<test::PostgresServer> server_;
};

inline std::filesystem::path temp_dir() {
  std::string tmpl = (std::filesystem::temp_directory_path() / "pbd-store-XXXXXX").string();
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  if (mkdtemp(buf.data()) == nullptr) throw std::runtime_error("mkdtemp");
  return buf.data();
}

inline std::string file_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Every stored version, as "id@version id@version ...": what the change-token
// tests compare.
inline std::string contents(ModelStore& store) {
  ModelFilter every;
  every.all_versions = true;
  std::string out;
  for (const auto& m : store.list(every)) out += m.id + "@" + std::to_string(m.version) + " ";
  return out;
}

// A fresh, empty database of one back end: a new SQLite file, or a new
// PostgreSQL database on the shared server.
class StoreTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    dir_ = temp_dir();
    if (GetParam() == "postgres") {
      auto& pg = Postgres::instance();
      PBD_REQUIRE_POSTGRES(pg.skip_reason());
      location_ = pg.server().create_database();
    } else {
      location_ = (dir_ / "models.db").string();
    }
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::unique_ptr<ModelStore> open(const StoreOptions& options = {}) {
    if (GetParam() == "postgres") return open_postgres_store(location_, options);
    return open_sqlite_store(location_, options);
  }

  std::filesystem::path dir_;
  std::string location_;
};

}  // namespace pbd::store::testing
