// What each back end does on its own: PostgreSQL's change token against
// a real server that this program starts (tests/support/postgres_server.hpp),
// SQLite's change token across processes, WAL mode and its refusal of
// corrupt, truncated and newer files; store URLs and unreachable servers.

#include "store_fixture.hpp"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <thread>

namespace pbd::store {
namespace {

using namespace pbd::store::testing;

// PostgreSQL's change token (model_store_postgres.cpp): own commits move it
// at once, another connection's once its notification arrived (waited for
// with a hang guard: delivery is asynchronous), reads never.
class PostgresTokenTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto& pg = Postgres::instance();
    PBD_REQUIRE_POSTGRES(pg.skip_reason());
    location_ = pg.server().create_database();
  }
  // True once `store`'s token is no longer `before` (nullopt counts: the
  // reader then asks the database).
  static bool moves(ModelStore& store, std::optional<std::uint64_t> before) {
    return test::eventually([&] { return store.change_token() != before; },
                            std::chrono::seconds(10));
  }
  std::string location_;
};

TEST_F(PostgresTokenTest, ChangesWithEveryCommitAndNotWithReads) {
  auto a = open_postgres_store(location_);
  auto b = open_postgres_store(location_);
  // Each commit below sends one notification, waited for before the next
  // step: none is still on its way when a token is compared for equality.
  const auto t_empty = b->change_token();
  ASSERT_TRUE(t_empty.has_value()) << "b listens from its opening";
  ASSERT_TRUE(a->put(sample_model(1)));
  ASSERT_TRUE(moves(*b, t_empty)) << "another connection's commit";
  const auto t0 = b->change_token();
  ASSERT_TRUE(t0.has_value());
  (void)b->list({});
  (void)b->get("model-1");
  EXPECT_EQ(b->change_token(), t0) << "reads change nothing";
  ASSERT_TRUE(a->put(sample_model(2)));
  EXPECT_TRUE(moves(*b, t0)) << "another connection's second commit";
  const auto before_own = b->change_token();
  ASSERT_TRUE(b->put(sample_model(3)));
  EXPECT_NE(b->change_token(), before_own) << "this connection's own commit, at once";
  const auto before_remove = b->change_token();
  EXPECT_EQ(a->remove("model-1"), 1);
  EXPECT_TRUE(moves(*b, before_remove)) << "a delete";
  // A write that bypasses the store (plain SQL) notifies too: the trigger.
  const auto before_sql = b->change_token();
  test::PostgresServer::execute(location_, "DELETE FROM models WHERE id = 'model-2'");
  EXPECT_TRUE(moves(*b, before_sql)) << "a plain SQL delete";
}

// What the gateway relies on: once the notifications of the commits so far
// have arrived, a token seen before means the contents seen then. Seeded
// random puts, deletes (some matching nothing) and pauses, against a
// reader whose listening connection is killed now and then (it missed
// notifications then: its token must move anyway).
TEST_F(PostgresTokenTest, EqualTokensMeanEqualContentsThroughListenerLoss) {
  auto writer = open_postgres_store(location_);
  auto reader = open_postgres_store(location_);
  // Backend pids of this database's listening connections.
  const auto listeners = [&] {
    pqxx::connection c(location_);
    pqxx::nontransaction n(c);
    std::set<int> pids;
    for (const auto& row :
         n.exec("SELECT pid FROM pg_stat_activity WHERE query = 'LISTEN pbd_store' "
                "AND datname = current_database()")) {
      pids.insert(row[0].as<int>());
    }
    return pids;
  };
  std::map<std::uint64_t, std::string> seen;
  std::mt19937 rng(23);
  int losses = 0;
  auto token = reader->change_token();
  for (int step = 0; step < 80; ++step) {
    const std::string now = contents(*reader);
    if (token) {
      const auto [it, fresh] = seen.emplace(*token, now);
      if (!fresh) {
        EXPECT_EQ(it->second, now)
            << "step " << step << ": token " << *token << " came back with other contents";
      }
    }
    const auto before = token;
    switch (rng() % 5) {
      case 0:
      case 1:
        ASSERT_TRUE(writer->put(sample_model(static_cast<int>(rng() % 4) + 1)));
        break;
      case 2:
        (void)writer->remove("model-" + std::to_string(rng() % 6 + 1),
                             1 + static_cast<int>(rng() % 3));
        break;
      case 3: {
        // The listeners' backends end (as in a server restart), then a
        // commit they may not hear of; then both stores listen again.
        const auto old = listeners();
        ASSERT_EQ(old.size(), 2U);
        test::PostgresServer::execute(
            location_,
            "SELECT pg_terminate_backend(pid) FROM pg_stat_activity "
            "WHERE query = 'LISTEN pbd_store' AND datname = current_database()");
        ASSERT_TRUE(writer->put(sample_model(static_cast<int>(rng() % 4) + 1)));
        ASSERT_TRUE(test::eventually(
            [&] {
              const auto now = listeners();
              return now.size() == 2 && std::none_of(now.begin(), now.end(),
                                                     [&](int pid) { return old.count(pid) > 0; });
            },
            std::chrono::seconds(10)))
            << "step " << step << ": the listeners did not come back";
        ++losses;
        break;
      }
      default:  // no change: nothing to wait for
        EXPECT_EQ(reader->change_token(), before) << "step " << step << ": no commit, same token";
        continue;
    }
    ASSERT_TRUE(moves(*reader, before)) << "step " << step;
    // Until the listener is back the reader asks the database (nullopt).
    ASSERT_TRUE(test::eventually([&] { return reader->change_token().has_value(); },
                                 std::chrono::seconds(10)));
    token = reader->change_token();
  }
  EXPECT_GT(losses, 5);
  EXPECT_GT(seen.size(), 30U);
}

class SqliteStoreTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = temp_dir(); }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // A store file with a few models, closed.
  std::filesystem::path filled() {
    const auto file = dir_ / "filled.db";
    auto store = open_sqlite_store(file);
    for (int n = 0; n < 200; ++n) EXPECT_TRUE(store->put(sample_model(n, 3)));
    return file;
  }

  // Expects open_sqlite_store(file) to throw StoreOpenError whose message
  // contains `words`, and the file to be byte-identical afterwards.
  static void expect_refused(const std::filesystem::path& file, const std::string& words) {
    const std::string before = file_bytes(file);
    try {
      (void)open_sqlite_store(file);
      ADD_FAILURE() << "opened " << file;
    } catch (const StoreOpenError& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
    }
    EXPECT_EQ(file_bytes(file), before) << "the file changed";
  }

  std::filesystem::path dir_;
};

TEST_F(SqliteStoreTest, ChangeTokenChangesWithEveryCommit) {
  const auto file = dir_ / "token.db";
  auto a = open_sqlite_store(file);
  auto b = open_sqlite_store(file);
  ASSERT_TRUE(a->put(sample_model(1)));
  const auto t0 = b->change_token();
  ASSERT_TRUE(t0.has_value());
  EXPECT_EQ(b->change_token(), t0) << "no commit, same token";
  (void)b->list({});
  EXPECT_EQ(b->change_token(), t0) << "reads change nothing";
  ASSERT_TRUE(a->put(sample_model(2)));
  const auto t1 = b->change_token();
  EXPECT_NE(t1, t0) << "another connection's commit";
  const auto own = b->change_token();
  ASSERT_TRUE(b->put(sample_model(3)));
  EXPECT_NE(b->change_token(), own) << "this connection's own commit";
  const auto before_remove = b->change_token();
  EXPECT_EQ(a->remove("model-1"), 1);
  EXPECT_NE(b->change_token(), before_remove) << "a delete";
}

// What the gateway relies on: whenever a token repeats one seen before, a
// read gives what it gave then. Seeded random commits, deletes (some that
// match nothing) and checkpoints that restart the WAL (back to frame 0,
// where a token made of the frame count alone would repeat).
TEST_F(SqliteStoreTest, EqualChangeTokensMeanEqualContents) {
  const auto file = dir_ / "token-restart.db";
  auto writer = open_sqlite_store(file);
  auto reader = open_sqlite_store(file);
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &raw), SQLITE_OK);
  sqlite3_busy_timeout(raw, 10000);
  // A connection that has read nothing yet does not know the file is in
  // WAL mode; its checkpoints would do nothing.
  ASSERT_EQ(sqlite3_exec(raw, "SELECT count(*) FROM models", nullptr, nullptr, nullptr), SQLITE_OK);
  std::map<std::uint64_t, std::string> seen;
  std::mt19937 rng(17);
  int restarts = 0;
  for (int step = 0; step < 150; ++step) {
    const auto token = reader->change_token();
    ASSERT_TRUE(token.has_value()) << "no writer is committing";
    const std::string now = contents(*reader);
    const auto [it, fresh] = seen.emplace(*token, now);
    if (!fresh) {
      EXPECT_EQ(it->second, now) << "step " << step << ": token " << *token
                                 << " came back with other contents";
    }
    switch (rng() % 5) {
      case 0:
      case 1:
        ASSERT_TRUE(writer->put(sample_model(static_cast<int>(rng() % 4) + 1)));
        break;
      case 2:
        (void)writer->remove("model-" + std::to_string(rng() % 6 + 1),
                             1 + static_cast<int>(rng() % 3));
        break;
      case 3: {
        int log = -1;
        int done = -1;
        ASSERT_EQ(sqlite3_wal_checkpoint_v2(raw, nullptr, SQLITE_CHECKPOINT_TRUNCATE, &log, &done),
                  SQLITE_OK);
        ASSERT_EQ(log, 0) << "the WAL was truncated: the next commit starts again at frame 1";
        ++restarts;
        break;
      }
      default:
        break;  // no change: the same token must come back
    }
  }
  sqlite3_close(raw);
  EXPECT_GT(restarts, 10);
  EXPECT_GT(seen.size(), 50U);
}

// Another process's commit moves the token of an open store object.
TEST_F(SqliteStoreTest, ChangeTokenSeesAnotherProcessCommit) {
  const auto file = dir_ / "token-process.db";
  auto reader = open_sqlite_store(file);
  const auto t0 = reader->change_token();
  ASSERT_TRUE(t0.has_value());
  for (int round = 0; round < 3; ++round) {
    const auto before = reader->change_token();
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      int code = 1;
      try {
        code = open_sqlite_store(file)->put(sample_model(round + 1)) ? 0 : 1;
      } catch (...) {
      }
      _exit(code);
    }
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    EXPECT_NE(reader->change_token(), before) << "round " << round;
    EXPECT_EQ(reader->list({}).size(), static_cast<std::size_t>(round + 1));
  }
}

// Two store objects on one file in this process, writes by other
// processes that close their connections: both objects see every commit,
// deletes included. (The failure this guards against, the WAL and -shm
// deleted under a process whose second store object had dropped its POSIX
// locks, showed in integration_gateway_models_test with two gateway store
// connections; this set-up passed before the fix as well.)
TEST_F(SqliteStoreTest, TwoStoreObjectsSeeOtherProcessesCommits) {
  const auto file = dir_ / "two-objects.db";
  ASSERT_TRUE(open_sqlite_store(file)->put(sample_model(1)));
  auto a = open_sqlite_store(file);
  (void)a->list({});
  auto b = open_sqlite_store(file);
  (void)a->list({});
  (void)b->list({});
  const auto in_child = [&](const std::function<bool(ModelStore&)>& write) {
    const pid_t pid = fork();
    if (pid == 0) {
      int code = 1;
      try {
        code = write(*open_sqlite_store(file)) ? 0 : 1;
      } catch (...) {
      }
      _exit(code);
    }
    int status = 0;
    return pid > 0 && waitpid(pid, &status, 0) == pid && WIFEXITED(status) &&
           WEXITSTATUS(status) == 0;
  };
  ASSERT_TRUE(in_child([](ModelStore& s) { return static_cast<bool>(s.put(sample_model(2))); }));
  EXPECT_EQ(a->list({}).size(), 2U);
  EXPECT_EQ(b->list({}).size(), 2U);
  ASSERT_TRUE(in_child([](ModelStore& s) { return s.remove("model-2") == 1; }));
  EXPECT_EQ(a->list({}).size(), 1U) << "a delete by another process";
  EXPECT_EQ(b->list({}).size(), 1U) << "a delete by another process";
  ASSERT_TRUE(in_child([](ModelStore& s) { return static_cast<bool>(s.put(sample_model(3))); }));
  EXPECT_EQ(a->list({}).size(), 2U);
  EXPECT_EQ(b->list({}).size(), 2U);
}

TEST_F(SqliteStoreTest, UsesWalMode) {
  const auto file = dir_ / "wal.db";
  auto store = open_sqlite_store(file);
  ASSERT_TRUE(store->put(sample_model(1)));
  EXPECT_TRUE(std::filesystem::exists(dir_ / "wal.db-wal"));
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &s, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), "wal");
  sqlite3_finalize(s);
  sqlite3_close(db);
}

TEST_F(SqliteStoreTest, RefusesAFileThatIsNotADatabase) {
  const auto file = dir_ / "notes.db";
  std::ofstream(file) << "these are my notes, not a database\n" << std::string(200, 'x');
  expect_refused(file, "not a SQLite database");
}

TEST_F(SqliteStoreTest, RefusesACorruptDatabase) {
  const auto file = filled();
  {
    // Overwrite pages 3 and up (b-tree pages of the tables) with garbage;
    // the header (page 1) stays valid.
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    const auto size = static_cast<long>(std::filesystem::file_size(file));
    ASSERT_GT(size, 4096L * 8);
    for (long off = 4096L * 2; off < size; off += 4096L * 3) {
      f.seekp(off);
      const std::string garbage(512, '\xA5');
      f.write(garbage.data(), static_cast<std::streamsize>(garbage.size()));
    }
  }
  expect_refused(file, "corrupt");
}

TEST_F(SqliteStoreTest, RefusesATruncatedDatabase) {
  const auto file = filled();
  std::filesystem::resize_file(file, std::filesystem::file_size(file) / 2);
  const std::string before = file_bytes(file);
  EXPECT_THROW((void)open_sqlite_store(file), StoreOpenError);
  EXPECT_EQ(file_bytes(file), before);
}

TEST_F(SqliteStoreTest, RefusesANewerSchema) {
  const auto file = filled();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "PRAGMA user_version = 99", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  expect_refused(file, "newer pbd");
}

TEST_F(SqliteStoreTest, ConcurrentProcessesShareOneFile) {
  // Two processes (fork) and this one write one file at once.
  const auto file = dir_ / "shared.db";
  { auto create = open_sqlite_store(file); }
  std::vector<pid_t> children;
  for (int c = 0; c < 2; ++c) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      int code = 0;
      try {
        auto store = open_sqlite_store(file);
        for (int i = 0; i < 30; ++i) {
          if (!store->put(sample_model(i, 1, "shared"))) code = 1;
        }
      } catch (...) {
        code = 2;
      }
      _exit(code);
    }
    children.push_back(pid);
  }
  auto store = open_sqlite_store(file);
  for (int i = 0; i < 30; ++i) ASSERT_TRUE(store->put(sample_model(i, 1, "shared")));
  for (const pid_t pid : children) {
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  }
  ModelFilter every;
  every.all_versions = true;
  every.limit = 1000;
  const auto rows = store->list(every);
  EXPECT_EQ(rows.size(), 90U);
  std::set<int> versions;
  for (const auto& r : rows) versions.insert(r.version);
  EXPECT_EQ(versions.size(), 90U);
  EXPECT_EQ(*versions.rbegin(), 90);
}

// Services start together and open one new store file at the same moment
// (the e2e test's five processes): every opener succeeds, none gets
// "database is locked" from the switch to WAL mode.
TEST(SqliteStoreOpenTest, OpenersOfOneNewFileAtOnceAllSucceed) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("pbd-store-open-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  constexpr int kRounds = 20, kOpeners = 6;
  int failures = 0;
  std::string first_error;
  for (int round = 0; round < kRounds; ++round) {
    const auto file = dir / ("models-" + std::to_string(round) + ".db");
    std::vector<pid_t> children;
    for (int k = 0; k < kOpeners; ++k) {
      const pid_t pid = fork();
      if (pid == 0) {
        try {
          (void)open_sqlite_store(file);
          _exit(0);
        } catch (const std::exception& e) {
          std::fprintf(stderr, "opener %d of round %d: %s\n", k, round, e.what());
          _exit(1);
        }
      }
      children.push_back(pid);
    }
    for (const pid_t pid : children) {
      int status = 0;
      waitpid(pid, &status, 0);
      if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) ++failures;
    }
    EXPECT_EQ(open_sqlite_store(file)->list().size(), 0U);
  }
  EXPECT_EQ(failures, 0) << "of " << kRounds * kOpeners << " openers (their errors are on stderr)";

  // The same, made certain: another connection holds the new file's lock
  // for writing (as an opener creating its tables) for 300 ms; the switch
  // to WAL reads first, then needs that lock, and SQLite answers such an
  // upgrade SQLITE_BUSY at once, without its busy handler.
  const auto held = dir / "held.db";
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(held.c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE; CREATE TABLE t(x); ", nullptr, nullptr, nullptr),
            SQLITE_OK);
  std::thread release([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    sqlite3_exec(other, "COMMIT", nullptr, nullptr, nullptr);
  });
  EXPECT_NO_THROW((void)open_sqlite_store(held));
  release.join();
  sqlite3_close(other);
  std::filesystem::remove_all(dir);
}

TEST(StoreUrlTest, OtherSchemesAndEmptyLocationsNameTheField) {
  for (const std::string url : {"mysql:pbd", "pbd-models.db", "sqlite:", "postgresql:"}) {
    try {
      (void)open_store(url);
      ADD_FAILURE() << url << " opened";
    } catch (const api::InputError& e) {
      EXPECT_EQ(e.field(), "store.url") << url;
      EXPECT_EQ(e.value(), url);
    }
  }
}

TEST(PostgresStoreTest, UnreachableServerIsAnOpenError) {
  PBD_REQUIRE_POSTGRES(test::postgres_bin_dir().empty() ? no_postgres_message() : std::string());
  const int port = test::free_port();
  EXPECT_THROW((void)open_postgres_store("host=127.0.0.1 port=" + std::to_string(port) +
                                         " dbname=pbd user=postgres connect_timeout=2"),
               StoreOpenError);
}

TEST(PostgresStoreTest, RefusesANewerSchema) {
  auto& pg = Postgres::instance();
  PBD_REQUIRE_POSTGRES(pg.skip_reason());
  const std::string db = pg.server().create_database();
  {
    auto store = open_postgres_store(db);
    ASSERT_TRUE(store->put(sample_model(1)));
  }
  // Pretend a newer pbd migrated it.
  test::PostgresServer::execute(db, "UPDATE pbd_schema SET version = 99");
  try {
    (void)open_postgres_store(db);
    FAIL() << "opened";
  } catch (const StoreOpenError& e) {
    EXPECT_NE(std::string(e.what()).find("newer pbd"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pbd::store
