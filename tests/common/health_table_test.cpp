#include "pbd/common/health_table.hpp"

#include <gtest/gtest.h>

namespace pbd::common {
namespace {

using namespace std::chrono_literals;
using Clock = HealthTable::Clock;

api::ServiceHealth beat(const std::string& name,
                        api::ServiceState state = api::ServiceState::kReady) {
  api::ServiceHealth h;
  h.service = name;
  h.state = state;
  return h;
}

const api::ServiceStatus& find(const std::vector<api::ServiceStatus>& all, const std::string& n) {
  for (const auto& s : all) {
    if (s.service == n) return s;
  }
  throw std::runtime_error("no " + n);
}

TEST(HealthTable, ExpectedServicesAreListedDownBeforeFirstHeartbeat) {
  HealthTable t({"motion", "gateway"}, 2s);
  const auto all = t.snapshot(Clock::time_point{});
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].service, "gateway");  // sorted
  EXPECT_FALSE(all[0].up);
  EXPECT_FALSE(all[0].heartbeat_age_s.has_value());
}

TEST(HealthTable, DownOnceTheHeartbeatIsOlderThanTheThreshold) {
  HealthTable t({"motion"}, 2s);
  const Clock::time_point t0{};
  t.update(beat("motion"), t0);
  EXPECT_TRUE(find(t.snapshot(t0 + 1s), "motion").up);
  EXPECT_TRUE(find(t.snapshot(t0 + 2s), "motion").up);
  const auto late = find(t.snapshot(t0 + 2001ms), "motion");
  EXPECT_FALSE(late.up);
  EXPECT_NEAR(*late.heartbeat_age_s, 2.001, 1e-9);
  t.update(beat("motion"), t0 + 5s);
  EXPECT_TRUE(find(t.snapshot(t0 + 5s), "motion").up) << "ready again after a new heartbeat";
}

TEST(HealthTable, GoneIsDownUntilTheNextHeartbeat) {
  HealthTable t({"learning"}, 2s);
  const Clock::time_point t0{};
  t.update(beat("learning"), t0);
  t.mark_gone("learning");
  EXPECT_FALSE(find(t.snapshot(t0), "learning").up);
  t.update(beat("learning"), t0 + 100ms);
  EXPECT_TRUE(find(t.snapshot(t0 + 100ms), "learning").up);
}

TEST(HealthTable, StoppingServiceIsNotUpAndUnknownServicesAreAdded) {
  HealthTable t({}, 2s);
  const Clock::time_point t0{};
  t.update(beat("extra", api::ServiceState::kStopping), t0);
  const auto all = t.snapshot(t0);
  ASSERT_EQ(all.size(), 1u);
  EXPECT_FALSE(all[0].up);
  t.mark_gone("never-seen");  // ignored, not added
  EXPECT_EQ(t.snapshot(t0).size(), 1u);
}

}  // namespace
}  // namespace pbd::common
