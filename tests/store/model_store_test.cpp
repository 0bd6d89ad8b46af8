// The model store, both back ends through one interface (StoreTest):
// versions, filters, delete, export/import, atomic writes, concurrent
// writers, migrations, opening by store URL.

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

TEST_P(StoreTest, PutMakesNewVersionsGetReadsThem) {
  auto store = open();
  EXPECT_EQ(store->schema_version(), kStoreSchemaVersion);
  auto m = sample_model(1);
  const auto k1 = store->put(m);
  ASSERT_TRUE(k1);
  EXPECT_EQ(k1.value().version, 1);
  m.name = "renamed";
  m.version = 17;  // ignored: the store assigns versions
  const auto k2 = store->put(m);
  ASSERT_TRUE(k2);
  EXPECT_EQ(k2.value().version, 2);
  EXPECT_GE(k2.value().created_at, k1.value().created_at);

  const auto latest = store->get(m.id);
  ASSERT_TRUE(latest);
  EXPECT_EQ(latest.value().version, 2);
  EXPECT_EQ(latest.value().name, "renamed");
  const auto first = store->get(m.id, 1);
  ASSERT_TRUE(first);
  EXPECT_EQ(first.value().name, sample_model(1).name);
  // The body is the model as given, with the assigned version.
  auto expected = sample_model(1);
  expected.version = 1;
  EXPECT_EQ(api::to_json(first.value()), api::to_json(expected));

  const auto missing = store->get("no-such-model");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().kind, StoreErrorKind::kNotFound);
  EXPECT_EQ(missing.error().field, "id");
  const auto missing_version = store->get(m.id, 3);
  ASSERT_FALSE(missing_version);
  EXPECT_EQ(missing_version.error().field, "version");
}

TEST_P(StoreTest, ExpectedLatestVersionConflicts) {
  auto store = open();
  const auto m = sample_model(2);
  ASSERT_TRUE(store->put(m, 0));
  const auto again = store->put(m, 0);
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().kind, StoreErrorKind::kVersionConflict);
  EXPECT_EQ(again.error().field, "version");
  const auto stale = store->put(m, 2);
  ASSERT_FALSE(stale);
  const auto next = store->put(m, 1);
  ASSERT_TRUE(next);
  EXPECT_EQ(next.value().version, 2);
}

TEST_P(StoreTest, InvalidModelIsAnInputErrorAndStoresNothing) {
  auto store = open();
  auto m = sample_model(3);
  m.actions[1].object_model.value = "ghost";
  try {
    (void)store->put(m);
    FAIL() << "no InputError";
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "actions[1].object_model.value");
  }
  m = sample_model(3);
  m.id = "bad id with spaces";
  EXPECT_THROW((void)store->put(m), api::InputError);
  EXPECT_TRUE(store->list({}).empty());
}

TEST_P(StoreTest, ListFilters) {
  auto store = open();
  // sample_model(n): hand right for even n, left for odd; labels rotate with n;
  // a pour in models n % 5 == 0.
  for (int n = 0; n < 10; ++n) ASSERT_TRUE(store->put(sample_model(n)));
  const auto t_mid = store->list({}).at(4).created_at;
  ASSERT_TRUE(store->put(sample_model(0)));  // model-0 version 2

  const auto ids = [](const std::vector<ModelSummary>& rows) {
    std::set<std::string> s;
    for (const auto& r : rows) s.insert(r.id + "@" + std::to_string(r.version));
    return s;
  };
  const auto all = store->list({});
  EXPECT_EQ(all.size(), 10U);  // latest versions only
  EXPECT_EQ(ids(all).count("model-0@2"), 1U);
  EXPECT_EQ(ids(all).count("model-0@1"), 0U);
  ModelFilter every;
  every.all_versions = true;
  EXPECT_EQ(store->list(every).size(), 11U);

  ModelFilter pour;
  pour.action_symbol = api::ActionSymbol::kPour;
  EXPECT_EQ(ids(store->list(pour)), (std::set<std::string>{"model-0@2", "model-5@1"}));

  ModelFilter left;
  left.hand = api::ActionHand::kLeft;
  EXPECT_EQ(store->list(left).size(), 5U);
  ModelFilter both;
  both.hand = api::ActionHand::kBoth;
  EXPECT_TRUE(store->list(both).empty());

  // "rice" is object 0 of n = 2, 7 and object 1 of n = 1, 6.
  ModelFilter rice;
  rice.object_label = "rice";
  EXPECT_EQ(ids(store->list(rice)),
            (std::set<std::string>{"model-1@1", "model-2@1", "model-6@1", "model-7@1"}));
  // Conjunction on one action: rice taken by the right hand (n even).
  rice.hand = api::ActionHand::kRight;
  EXPECT_EQ(ids(store->list(rice)), (std::set<std::string>{"model-2@1", "model-6@1"}));

  ModelFilter demo;
  demo.demonstration = "demo-7";
  EXPECT_EQ(ids(store->list(demo)), (std::set<std::string>{"model-7@1"}));

  // One id: its latest version, or with all_versions its history.
  ModelFilter one;
  one.id = "model-0";
  EXPECT_EQ(ids(store->list(one)), (std::set<std::string>{"model-0@2"}));
  one.all_versions = true;
  EXPECT_EQ(ids(store->list(one)), (std::set<std::string>{"model-0@1", "model-0@2"}));
  one.id = "model-99";
  EXPECT_TRUE(store->list(one).empty());

  ModelFilter after;
  after.created_after = t_mid;
  for (const auto& r : store->list(after)) EXPECT_GT(r.created_at, t_mid);

  ModelFilter page;
  page.limit = 3;
  page.offset = 2;
  const auto rows = store->list(page);
  ASSERT_EQ(rows.size(), 3U);
  EXPECT_EQ(rows[0].id, all[2].id);
  EXPECT_EQ(rows[0].actions, 4);
}

TEST_P(StoreTest, MergedDemonstrationsAreFilterable) {
  auto store = open();
  auto m = sample_model(4, 1, "merged");
  m.merged_from = {m.provenance, m.provenance};
  m.merged_from[0].demonstration_id = "demo-a";
  m.merged_from[1].demonstration_id = "demo-b";
  ASSERT_TRUE(store->put(m));
  ModelFilter f;
  f.demonstration = "demo-b";
  ASSERT_EQ(store->list(f).size(), 1U);
  EXPECT_EQ(store->list(f)[0].id, "merged");
}

TEST_P(StoreTest, DeleteNeverReusesVersions) {
  auto store = open();
  const auto m = sample_model(5);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(store->put(m));
  EXPECT_EQ(store->remove(m.id, 3), 1);
  EXPECT_EQ(store->remove(m.id, 3), 0);
  EXPECT_EQ(store->get(m.id).value().version, 2);
  const auto k = store->put(m);
  ASSERT_TRUE(k);
  EXPECT_EQ(k.value().version, 4);  // 3 was given out once
  EXPECT_EQ(store->remove(m.id), 3);
  EXPECT_FALSE(store->get(m.id));
  EXPECT_TRUE(store->list({}).empty());
  ModelFilter pour;
  pour.action_symbol = api::ActionSymbol::kPour;  // the index rows went too
  EXPECT_TRUE(store->list(pour).empty());
  EXPECT_EQ(store->remove("never-stored"), 0);
}

TEST_P(StoreTest, ExportImportRoundTrip) {
  auto store = open();
  for (int n = 0; n < 4; ++n) ASSERT_TRUE(store->put(sample_model(n)));
  ASSERT_TRUE(store->put(sample_model(1)));
  const json doc = store->export_json();
  ASSERT_EQ(doc["models"].size(), 5U);

  // Into an empty SQLite store, whatever the back end of the source.
  auto other = open_sqlite_store(dir_ / "copy.db");
  const auto added = other->import_json(doc);
  ASSERT_TRUE(added);
  EXPECT_EQ(added.value(), 5);
  EXPECT_EQ(other->export_json(), doc);
  EXPECT_EQ(other->get("model-1").value().version, 2);
  // Importing again adds nothing; versions and times are kept.
  EXPECT_EQ(other->import_json(doc).value(), 0);
  ModelFilter every;
  every.all_versions = true;
  EXPECT_EQ(store->list(every).front().created_at, other->list(every).front().created_at);
  // New puts continue after the imported versions.
  EXPECT_EQ(other->put(sample_model(1)).value().version, 3);
}

TEST_P(StoreTest, ImportIsAllOrNothing) {
  auto store = open();
  ASSERT_TRUE(store->put(sample_model(1)));
  json doc = store->export_json();
  // A new model first, then model-1 v1 with a different body: a conflict.
  json fresh = doc["models"][0];
  fresh["model"]["id"] = "fresh";
  json changed = doc["models"][0];
  changed["model"]["name"] = "changed";
  doc["models"] = json::array({fresh, changed});
  const auto r = store->import_json(doc);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().kind, StoreErrorKind::kVersionConflict);
  EXPECT_EQ(r.error().field, "models[1].model.version");
  EXPECT_FALSE(store->get("fresh"));

  json bad = doc;
  bad["models"][1]["model"]["actions"][0]["hand"]["value"] = "tentacle";
  try {
    (void)store->import_json(bad);
    FAIL() << "no InputError";
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "models[1].model.actions[0].hand.value");
  }
  EXPECT_FALSE(store->get("fresh"));
  EXPECT_THROW((void)store->import_json(json{{"format", "something else"}}), api::InputError);
}

// The JSON of `m` as stored version 1.
json versioned(api::TaskModel m) {
  m.version = 1;
  return api::to_json(m);
}

TEST_P(StoreTest, FailureInTheMiddleOfAWriteLeavesNothing) {
  for (const std::string stage : {"model", "index", "commit"}) {
    SCOPED_TRACE(stage);
    StoreOptions options;
    options.fault_hook = [stage](std::string_view s) {
      if (s == stage) throw std::runtime_error("injected failure at " + std::string(s));
    };
    auto store = open(options);
    const auto m = sample_model(6, 2, "atomic-" + stage);
    EXPECT_THROW((void)store->put(m), std::runtime_error);
    EXPECT_FALSE(store->get(m.id));
    ModelFilter f;
    f.demonstration = m.provenance.demonstration_id;
    f.all_versions = true;
    EXPECT_TRUE(store->list(f).empty());
    EXPECT_THROW((void)store->import_json(
                     json{{"format", "pbd.model_store"},
                          {"format_version", 1},
                          {"models", json::array({{{"created_at", "2024-01-01T00:00:00.000Z"},
                                                   {"model", versioned(m)}}})}}),
                 std::runtime_error);
    EXPECT_FALSE(store->get(m.id));
    // The store still works, and the failed put gave out no version.
    auto healthy = open();
    EXPECT_EQ(healthy->put(m).value().version, 1);
    EXPECT_EQ(healthy->remove(m.id), 1);
  }
}

TEST_P(StoreTest, ConcurrentWritersGetDistinctVersions) {
  constexpr int kThreads = 4;
  constexpr int kPuts = 20;
  { auto create = open(); }  // schema in place before the race
  std::vector<std::vector<int>> versions(kThreads);
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      try {
        auto store = open();  // one store object (connection) per writer
        for (int i = 0; i < kPuts; ++i) {
          const auto k = store->put(sample_model(t * 100 + i, 1, "shared"));
          if (k) versions[static_cast<std::size_t>(t)].push_back(k.value().version);
          if (!store->put(sample_model(i, 1, "own-" + std::to_string(t)))) ++failures;
        }
      } catch (const std::exception& e) {
        ADD_FAILURE() << e.what();
        ++failures;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(failures.load(), 0);
  std::set<int> all;
  for (const auto& v : versions) all.insert(v.begin(), v.end());
  EXPECT_EQ(all.size(), static_cast<std::size_t>(kThreads * kPuts));
  EXPECT_EQ(*all.begin(), 1);
  EXPECT_EQ(*all.rbegin(), kThreads * kPuts);
  auto store = open();
  ModelFilter every;
  every.all_versions = true;
  every.limit = 10000;
  EXPECT_EQ(store->list(every).size(), static_cast<std::size_t>(kThreads * kPuts * 2));
  for (int v = 1; v <= kThreads * kPuts; ++v) {
    const auto m = store->get("shared", v);
    ASSERT_TRUE(m) << v;
    EXPECT_EQ(m.value().version, v);
  }
}

TEST_P(StoreTest, OneStoreSharedByThreads) {
  auto store = open();
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 10; ++i) {
        EXPECT_TRUE(store->put(sample_model(i, 1, "thread-" + std::to_string(t))));
        EXPECT_FALSE(store->list({}).empty());
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(store->get("thread-3").value().version, 10);
}

TEST_P(StoreTest, MigratesOlderSchema) {
  StoreOptions v1;
  v1.schema_version = 1;
  {
    auto old = open(v1);
    EXPECT_EQ(old->schema_version(), 1);
    for (int n = 0; n < 6; ++n) ASSERT_TRUE(old->put(sample_model(n)));
  }
  auto store = open();
  EXPECT_EQ(store->schema_version(), kStoreSchemaVersion);
  // The migration filled the filter tables from the stored bodies.
  ModelFilter pour;
  pour.action_symbol = api::ActionSymbol::kPour;
  EXPECT_EQ(store->list(pour).size(), 2U);  // model-0 and model-5
  ModelFilter demo;
  demo.demonstration = "demo-3";
  EXPECT_EQ(store->list(demo).size(), 1U);
  EXPECT_EQ(store->get("model-4").value().version, 1);
}

INSTANTIATE_TEST_SUITE_P(Backends, StoreTest, ::testing::Values("sqlite", "postgres"),
                         [](const auto& info) { return info.param; });

TEST_P(StoreTest, OpensByStoreUrl) {
  // store.url as the services give it: the scheme picks the back end.
  const std::string url = (GetParam() == "postgres" ? "postgresql:" : "sqlite:") + location_;
  {
    auto store = open_store(url);
    ASSERT_TRUE(store->put(sample_model(3, 2, "by-url")));
  }
  auto again = open();  // the same database opened directly
  const auto got = again->get("by-url");
  ASSERT_TRUE(got);
  EXPECT_EQ(got.value().version, 1);
}

}  // namespace
}  // namespace pbd::store
