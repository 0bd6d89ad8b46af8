// The gateway's plain-C++ parts, driven directly: the token file and its
// checks (services/gateway/auth.hpp), the state boards the event streams
// wait on (board.hpp), the plans section of a served report (plan_report.hpp).

#include <gtest/gtest.h>

#include <thread>

#include "auth.hpp"
#include "board.hpp"
#include "pbd/api/error.hpp"
#include "plan_report.hpp"

namespace pbd::gateway {
namespace {

using namespace std::chrono_literals;

const std::string kRead = "read-token-0123456789";
const std::string kBoth = "both-token-0123456789";

TokenSet sample() {
  return TokenSet::parse(
      "# tokens\n\n" + kRead + " read   # a reader\n  " + kBoth + "\tread,submit\n", "tokens");
}

TEST(Tokens, ScopesDecideBetween401And403) {
  const TokenSet t = sample();
  EXPECT_EQ(t.size(), 2U);
  EXPECT_EQ(t.check("Bearer " + kRead, kScopeRead), AuthOutcome::kOk);
  EXPECT_EQ(t.check("Bearer " + kRead, kScopeSubmit), AuthOutcome::kMissingScope);
  EXPECT_EQ(t.check("Bearer " + kBoth, kScopeSubmit), AuthOutcome::kOk);
  EXPECT_EQ(t.check("Bearer " + kBoth, kScopeRead), AuthOutcome::kOk);
  EXPECT_EQ(t.check(std::nullopt, kScopeRead), AuthOutcome::kMissing);
  EXPECT_EQ(t.check("Basic " + kRead, kScopeRead), AuthOutcome::kMissing);
  EXPECT_EQ(t.check("Bearer ", kScopeRead), AuthOutcome::kMissing);
  EXPECT_EQ(t.check("Bearer " + kRead + "x", kScopeRead), AuthOutcome::kInvalidToken);
  EXPECT_EQ(t.check("Bearer " + kRead.substr(0, kRead.size() - 1), kScopeRead),
            AuthOutcome::kInvalidToken);
  EXPECT_EQ(t.check("bearer " + kRead, kScopeRead), AuthOutcome::kMissing)
      << "the scheme is case-sensitive here";
}

TEST(Tokens, DisabledAllowsEverythingAndAnEmptyFileNothing) {
  EXPECT_EQ(TokenSet::disabled().check(std::nullopt, kScopeSubmit), AuthOutcome::kOk);
  EXPECT_FALSE(TokenSet::disabled().enabled());
  const TokenSet none = TokenSet::parse("# nobody\n", "tokens");
  EXPECT_TRUE(none.enabled());
  EXPECT_EQ(none.check("Bearer " + kRead, kScopeRead), AuthOutcome::kInvalidToken);
}

TEST(Tokens, BadLinesNameFileAndLine) {
  const auto field_of = [](const std::string& text) {
    try {
      (void)TokenSet::parse(text, "tokens");
    } catch (const api::InputError& e) {
      return e.field();
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(field_of(kRead + " read\nshort read\n"), "tokens:2");
  EXPECT_EQ(field_of(kRead + "\n"), "tokens:1") << "no scope";
  EXPECT_EQ(field_of(kRead + " read,admin\n"), "tokens:1") << "unknown scope";
  EXPECT_EQ(field_of(kRead + " read submit\n"), "tokens:1") << "scopes are one comma list";
  EXPECT_EQ(field_of(kRead + " read\n" + kRead + " submit\n"), "tokens:2") << "listed twice";
  EXPECT_EQ(field_of(std::string(300, 'a') + " read\n"), "tokens:1") << "too long";
  try {
    (void)TokenSet::from_file("/nonexistent/pbd-tokens");
    ADD_FAILURE() << "read a missing file";
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "gateway.token_file");
  }
}

TEST(Board, KeepsTheLatestPerKeyWithRevisions) {
  Board b(2);
  EXPECT_FALSE(b.get("a"));
  b.put("a", {{"state", "queued"}});
  b.put("a", {{"state", "playing"}});
  auto a = b.get("a");
  ASSERT_TRUE(a);
  EXPECT_EQ(a->revision, 2U);
  EXPECT_EQ(a->doc.at("state"), "playing");
  b.put("b", {{"n", 1}});
  b.put("c", {{"n", 2}});  // over capacity: "a" (oldest put) goes
  EXPECT_FALSE(b.get("a"));
  EXPECT_TRUE(b.get("b"));
  EXPECT_EQ(b.all().size(), 2U);
  b.erase("b");
  EXPECT_FALSE(b.get("b"));
}

TEST(Board, WaitNewerWakesOnPutAndOnClose) {
  Board b;
  b.put("j", {{"state", "queued"}});
  EXPECT_EQ(b.wait_newer("j", 0, 0ms)->revision, 1U) << "a newer revision is there already";
  EXPECT_FALSE(b.wait_newer("j", 1, 10ms)) << "nothing newer: times out";
  EXPECT_FALSE(b.wait_newer("nope", 0, 10ms)) << "absent key";
  std::thread writer([&] {
    std::this_thread::sleep_for(20ms);
    b.put("j", {{"state", "playing"}});
  });
  const auto next = b.wait_newer("j", 1, 10s);  // hang guard; returns at the put
  writer.join();
  ASSERT_TRUE(next);
  EXPECT_EQ(next->doc.at("state"), "playing");
  std::thread closer([&] {
    std::this_thread::sleep_for(20ms);
    b.close();
  });
  EXPECT_FALSE(b.wait_newer("j", 2, 10s)) << "close() ends the wait";
  closer.join();
  EXPECT_TRUE(b.closed());
}

// A Plan resource as the gateway keeps it, for model `id` version `v`.
nlohmann::json plan_doc(const std::string& plan_id, const std::string& id, int v, bool reached) {
  using nlohmann::json;
  json motion = {
      {"kind", "approach"},
      {"trajectory",
       {{"points", json::array({{{"time_from_start", {{"sec", 2}, {"nanosec", 500000000}}}}})}}}};
  json plan = {{"model", {{"id", id}, {"version", v}, {"name", "pour"}}},
               {"scene_source", "request"},
               {"complete", true},
               {"planning_time_s", 0.42},
               {"duration_s", 12.5},
               {"fallbacks", json::array({"action 0 (power_grasp, left hand): dropped hand: the "
                                          "left hand cannot reach <cup-1>"})},
               {"binding", json::array({{{"model_object", "cup"},
                                         {"label", "cup"},
                                         {"scene_object", "cup-1"},
                                         {"hue_distance", 0.01},
                                         {"size_difference", 0.02}}})},
               {"actions", json::array({{{"index", 0},
                                         {"symbol", "power_grasp"},
                                         {"hand", "left"},
                                         {"hand_used", "right"},
                                         {"object_model", "cup"},
                                         {"done", true},
                                         {"dropped", json::array({{{"attribute", "hand"},
                                                                   {"reason", "out of reach"}}})},
                                         {"motions", json::array({motion})}}})},
               {"execution",
                {{"goal_reached", reached},
                 {"goals", json::array({{{"step", 0},
                                         {"object", "cup-1"},
                                         {"reference", "table"},
                                         {"expected", {0.0, 0.1, 0.0}},
                                         {"actual", {0.004, 0.1, 0.0}},
                                         {"error_m", 0.004},
                                         {"ok", reached}}})}}}};
  return {{"id", plan_id}, {"state", "planned"}, {"plan", plan}, {"error", nullptr}};
}

TEST(PlanReport, TheModelsPlansInOrderWithFallbacksMotionsAndTheCheck) {
  const std::vector<nlohmann::json> docs = {
      plan_doc("plan-b", "pour", 2, true),
      plan_doc("plan-x", "pour", 1, true),
      plan_doc("plan-a", "pour", 2, false),
      plan_doc("plan-y", "other", 2, true),
      {{"id", "plan-z"}, {"state", "planning"}, {"plan", nullptr}}};
  const auto mine = plans_of_model(docs, "pour", 2);
  ASSERT_EQ(mine.size(), 2U);
  EXPECT_EQ(mine[0].at("id"), "plan-a");
  EXPECT_EQ(mine[1].at("id"), "plan-b");

  const std::string html = plans_section_html(mine);
  EXPECT_NE(html.find("<h2>Plans made from this task</h2>"), std::string::npos);
  EXPECT_NE(html.find("href='/v1/plans/plan-a'"), std::string::npos);
  // Texts from the documents are escaped, never markup.
  EXPECT_NE(html.find("cannot reach &lt;cup-1&gt;"), std::string::npos) << html;
  EXPECT_EQ(html.find("<cup-1>"), std::string::npos);
  EXPECT_NE(html.find("left → right"), std::string::npos);
  EXPECT_NE(html.find("<b>hand</b>: out of reach"), std::string::npos);
  EXPECT_NE(html.find("approach 2.5"), std::string::npos) << "the motion and how long it lasts";
  EXPECT_NE(html.find("the goal is <b>not</b> reached"), std::string::npos);
  EXPECT_NE(html.find("the goal is reached"), std::string::npos);
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_NE(html.find("<td>4</td>"), std::string::npos) << "the 4 mm error";
  EXPECT_NE(plans_section_html({}).find("None yet"), std::string::npos);

  EXPECT_EQ(insert_before_body_end("<html><body><p>a</p></body></html>", "<h2>P</h2>"),
            "<html><body><p>a</p><h2>P</h2></body></html>");
  EXPECT_EQ(insert_before_body_end("<p>a</p>", "<h2>P</h2>"), "<p>a</p><h2>P</h2>");
}

}  // namespace
}  // namespace pbd::gateway
