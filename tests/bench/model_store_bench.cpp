// Model store throughput at 10,000 stored models, both back ends: put (a
// new version, one transaction, with validation and the filter rows), get
// (latest version, parsed into a TaskModel) and a filtered list (an action
// symbol and hand on one action, latest versions only, first 100 rows). The
// baseline in the same run is the bare driver on a one-table schema (no
// versions, no filter rows, no JSON): insert the same body text, select it
// by key. Prints store time / bare-driver time for put and get per back end.
// PostgreSQL: a temporary cluster this program starts (as for the tests);
// skipped if the server binaries are absent.
//
//   build/tests/model_store_bench [--benchmark_min_time=...]

#include <benchmark/benchmark.h>
#include <sqlite3.h>

#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <pqxx/pqxx>
#include <random>

#include <nlohmann/json.hpp>

#include "pbd/api/model_json.hpp"
#include "pbd/store/model_store.hpp"
#include "postgres_server.hpp"
#include "ratio_reporter.hpp"
#include "sample_models.hpp"

namespace {

using pbd::store::ModelFilter;
using pbd::store::ModelStore;

constexpr int kModels = 10000;

// The fixture of one back end: a store holding kModels models and a bare
// table with the same bodies.
struct Backend {
  std::unique_ptr<ModelStore> store;
  int next = kModels;
  std::mt19937_64 rng{7};
};

std::filesystem::path& temp_dir() {
  static std::filesystem::path dir = [] {
    std::string tmpl = (std::filesystem::temp_directory_path() / "pbd-bench-XXXXXX").string();
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    if (mkdtemp(buf.data()) == nullptr) throw std::runtime_error("mkdtemp");
    return std::filesystem::path(buf.data());
  }();
  return dir;
}

std::unique_ptr<pbd::test::PostgresServer>& pg_server() {
  static std::unique_ptr<pbd::test::PostgresServer> s;
  return s;
}

std::string& pg_connection() {
  static std::string c;
  return c;
}

// An export document with kModels models, for a fast fill (one transaction).
nlohmann::json fill_document() {
  nlohmann::json models = nlohmann::json::array();
  for (int n = 0; n < kModels; ++n) {
    auto m = pbd::test::sample_model(n, 3);
    m.version = 1;
    models.push_back({{"created_at", "2024-01-01T00:00:00.000Z"}, {"model", pbd::api::to_json(m)}});
  }
  return {{"format", "pbd.model_store"}, {"format_version", 1}, {"models", models}};
}

Backend& backend(const std::string& name) {
  static std::map<std::string, Backend> all;
  auto it = all.find(name);
  if (it != all.end()) return it->second;
  Backend b;
  if (name == "sqlite") {
    b.store = pbd::store::open_sqlite_store(temp_dir() / "bench.db");
  } else {
    b.store = pbd::store::open_postgres_store(pg_connection());
  }
  if (!b.store->import_json(fill_document())) throw std::runtime_error("fill failed");
  return all.emplace(name, std::move(b)).first->second;
}

bool have_postgres() { return !pg_connection().empty(); }

void BM_Put(benchmark::State& state, const std::string& name) {
  if (name == "postgres" && !have_postgres())
    return state.SkipWithError("no PostgreSQL server binaries");
  auto& b = backend(name);
  for (auto _ : state) {
    auto k = b.store->put(pbd::test::sample_model(b.next++, 3));
    if (!k) state.SkipWithError("put failed");
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_Get(benchmark::State& state, const std::string& name) {
  if (name == "postgres" && !have_postgres())
    return state.SkipWithError("no PostgreSQL server binaries");
  auto& b = backend(name);
  std::uniform_int_distribution<int> pick(0, kModels - 1);
  for (auto _ : state) {
    auto m = b.store->get("model-" + std::to_string(pick(b.rng)));
    if (!m) state.SkipWithError("get failed");
    benchmark::DoNotOptimize(m);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_ListFiltered(benchmark::State& state, const std::string& name) {
  if (name == "postgres" && !have_postgres())
    return state.SkipWithError("no PostgreSQL server binaries");
  auto& b = backend(name);
  ModelFilter f;
  f.action_symbol = pbd::api::ActionSymbol::kPour;
  f.hand = pbd::api::ActionHand::kLeft;
  f.limit = 100;
  std::size_t rows = 0;
  for (auto _ : state) {
    const auto r = b.store->list(f);
    rows = r.size();
    benchmark::DoNotOptimize(rows);
  }
  state.counters["rows"] = static_cast<double>(rows);
  state.SetItemsProcessed(state.iterations());
}

// ------------------------------------------------ bare drivers (baseline)

struct BareSqlite {
  sqlite3* db = nullptr;
  sqlite3_stmt* ins = nullptr;
  sqlite3_stmt* sel = nullptr;
  std::string body;
  int next = 0;
  BareSqlite() {
    sqlite3_open((temp_dir() / "bare.db").c_str(), &db);
    sqlite3_exec(db,
                 "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;"
                 "CREATE TABLE bare (id TEXT PRIMARY KEY, body TEXT NOT NULL)",
                 nullptr, nullptr, nullptr);
    sqlite3_prepare_v2(db, "INSERT INTO bare (id, body) VALUES (?1, ?2)", -1, &ins, nullptr);
    sqlite3_prepare_v2(db, "SELECT body FROM bare WHERE id = ?1", -1, &sel, nullptr);
    body = pbd::api::to_json(pbd::test::sample_model(0, 3)).dump();
    sqlite3_exec(db, "BEGIN", nullptr, nullptr, nullptr);
    for (; next < kModels; ++next) insert();
    sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr);
  }
  void insert() {
    const std::string id = "model-" + std::to_string(next);
    sqlite3_bind_text(ins, 1, id.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(ins, 2, body.c_str(), static_cast<int>(body.size()), SQLITE_STATIC);
    sqlite3_step(ins);
    sqlite3_reset(ins);
  }
};

BareSqlite& bare_sqlite() {
  static BareSqlite b;
  return b;
}

void BM_BarePut_sqlite(benchmark::State& state) {
  auto& b = bare_sqlite();
  for (auto _ : state) {
    sqlite3_exec(b.db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr);
    ++b.next;
    b.insert();
    sqlite3_exec(b.db, "COMMIT", nullptr, nullptr, nullptr);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_BareGet_sqlite(benchmark::State& state) {
  auto& b = bare_sqlite();
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> pick(0, kModels - 1);
  for (auto _ : state) {
    const std::string id = "model-" + std::to_string(pick(rng));
    sqlite3_bind_text(b.sel, 1, id.c_str(), -1, SQLITE_TRANSIENT);
    if (sqlite3_step(b.sel) != SQLITE_ROW) state.SkipWithError("bare get failed");
    std::string body(reinterpret_cast<const char*>(sqlite3_column_text(b.sel, 0)));
    benchmark::DoNotOptimize(body);
    sqlite3_reset(b.sel);
  }
  state.SetItemsProcessed(state.iterations());
}

struct BarePostgres {
  std::unique_ptr<pqxx::connection> c;
  std::string body;
  int next = 0;
  BarePostgres() {
    c = std::make_unique<pqxx::connection>(pg_connection());
    body = pbd::api::to_json(pbd::test::sample_model(0, 3)).dump();
    pqxx::work w(*c);
    w.exec0("CREATE TABLE bare (id TEXT PRIMARY KEY, body TEXT NOT NULL)");
    for (; next < kModels; ++next)
      w.exec_params0("INSERT INTO bare (id, body) VALUES ($1, $2)", "model-" + std::to_string(next),
                     body);
    w.commit();
  }
};

BarePostgres& bare_postgres() {
  static BarePostgres b;
  return b;
}

void BM_BarePut_postgres(benchmark::State& state) {
  if (!have_postgres()) return state.SkipWithError("no PostgreSQL server binaries");
  auto& b = bare_postgres();
  for (auto _ : state) {
    pqxx::work w(*b.c);
    w.exec_params0("INSERT INTO bare (id, body) VALUES ($1, $2)",
                   "model-" + std::to_string(++b.next), b.body);
    w.commit();
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_BareGet_postgres(benchmark::State& state) {
  if (!have_postgres()) return state.SkipWithError("no PostgreSQL server binaries");
  auto& b = bare_postgres();
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> pick(0, kModels - 1);
  for (auto _ : state) {
    pqxx::read_transaction t(*b.c);
    const auto r =
        t.exec_params("SELECT body FROM bare WHERE id = $1", "model-" + std::to_string(pick(rng)));
    if (r.empty()) state.SkipWithError("bare get failed");
    std::string body = r[0][0].as<std::string>();
    benchmark::DoNotOptimize(body);
  }
  state.SetItemsProcessed(state.iterations());
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const auto bin = pbd::test::postgres_bin_dir();
  if (!bin.empty()) {
    pg_server() = std::make_unique<pbd::test::PostgresServer>(bin);
    pg_connection() = pg_server()->create_database();
  } else {
    std::printf("PostgreSQL server binaries not found: the postgres benchmarks are skipped\n");
  }
  for (const std::string name : {"sqlite", "postgres"}) {
    benchmark::RegisterBenchmark(("BM_Put/" + name).c_str(), BM_Put, name)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("BM_Get/" + name).c_str(), BM_Get, name)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("BM_ListFiltered/" + name).c_str(), BM_ListFiltered, name)
        ->Unit(benchmark::kMicrosecond);
  }
  benchmark::RegisterBenchmark("BM_BarePut/sqlite", BM_BarePut_sqlite)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_BareGet/sqlite", BM_BareGet_sqlite)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_BarePut/postgres", BM_BarePut_postgres)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_BareGet/postgres", BM_BareGet_postgres)
      ->Unit(benchmark::kMicrosecond);
  pbd::bench::RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  std::printf("\n%d models stored before timing (3 grasp/release pairs each)\n", kModels);
  for (const std::string name : {"sqlite", "postgres"}) {
    const double put = reporter.time("BM_Put/" + name),
                 bare_put = reporter.time("BM_BarePut/" + name);
    const double get = reporter.time("BM_Get/" + name),
                 bare_get = reporter.time("BM_BareGet/" + name);
    const double list = reporter.time("BM_ListFiltered/" + name);
    if (put > 0 && bare_put > 0) {
      std::printf("%-8s put: %6.0f /s, store / bare-driver time %.2f\n", name.c_str(), 1e6 / put,
                  put / bare_put);
    }
    if (get > 0 && bare_get > 0) {
      std::printf("%-8s get: %6.0f /s, store / bare-driver time %.2f\n", name.c_str(), 1e6 / get,
                  get / bare_get);
    }
    if (list > 0)
      std::printf("%-8s filtered list (100 rows): %6.0f /s\n", name.c_str(), 1e6 / list);
  }
  benchmark::Shutdown();
  pg_server().reset();
  std::filesystem::remove_all(temp_dir());
  return 0;
}
