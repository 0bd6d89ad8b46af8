#include "pbd/api/health.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace pbd::api {
namespace {

TEST(ServiceState, WireValuesRoundTripAndUnknownIsRejected) {
  for (std::uint8_t w = 0; w <= 3; ++w) {
    auto s = service_state_from_wire(w);
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(static_cast<std::uint8_t>(*s), w);
  }
  EXPECT_FALSE(service_state_from_wire(4).has_value());
  EXPECT_FALSE(service_state_from_wire(255).has_value());
  EXPECT_EQ(to_string(ServiceState::kDegraded), "degraded");
}

TEST(ServiceStatusJson, NeverSeenServiceIsDownWithNulls) {
  ServiceStatus s;
  s.service = "motion";
  const auto j = to_json(s);
  EXPECT_EQ(j.at("name"), "motion");
  EXPECT_EQ(j.at("state"), "down");
  EXPECT_FALSE(j.at("up").get<bool>());
  EXPECT_TRUE(j.at("heartbeat_age_s").is_null());
  EXPECT_TRUE(j.at("reported_state").is_null());
}

TEST(ServiceStatusJson, StaleServiceKeepsItsReportedState) {
  ServiceStatus s;
  s.service = "learning";
  s.up = false;
  s.last = ServiceHealth{"learning", ServiceState::kReady, "0.1.0", 12.5, "disk full", 42, "h", 7};
  s.heartbeat_age_s = 2.5;
  const auto j = to_json(s);
  EXPECT_EQ(j.at("state"), "down");
  EXPECT_EQ(j.at("reported_state"), "ready");
  EXPECT_EQ(j.at("last_error"), "disk full");
  EXPECT_DOUBLE_EQ(j.at("heartbeat_age_s").get<double>(), 2.5);
  EXPECT_EQ(j.at("pid"), 42);
}

}  // namespace
}  // namespace pbd::api
