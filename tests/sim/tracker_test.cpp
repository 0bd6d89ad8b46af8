#include "pbd/sim/tracker.hpp"

#include <gtest/gtest.h>

namespace pbd::sim {
namespace {

TEST(TrackerSimulator, IsDeterministicForASeedAndTimedAsThePaperSays) {
  const auto subjects = make_subjects(5, 7);
  EXPECT_EQ(make_subjects(5, 7)[3].hand_scale, subjects[3].hand_scale);
  TrackerSimulator a(1), b(1);
  const auto da = a.demonstrate(subjects[0], api::HumanGrasp::kPowerSphere);
  const auto db = b.demonstrate(subjects[0], api::HumanGrasp::kPowerSphere);
  ASSERT_EQ(da.samples.size(), db.samples.size());
  EXPECT_EQ(da.samples.back().tips[2], db.samples.back().tips[2]);
  EXPECT_EQ(da.robot, api::RobotGrasp::kSphere);
  // The object starts to move about 1 s after the grasp closes (§VI.B).
  EXPECT_GE(da.object_moves_s - da.closed_s, 0.8);
  EXPECT_LE(da.object_moves_s - da.closed_s, 1.2);
  EXPECT_LT(da.grasp_start_s, da.closed_s);
  // 30 Hz with increasing stamps.
  for (std::size_t i = 1; i < da.samples.size(); ++i) {
    EXPECT_NEAR(da.samples[i].stamp_s - da.samples[i - 1].stamp_s, 1.0 / 30, 1e-9);
  }
  for (const auto& s : subjects) {
    EXPECT_GE(s.speed, 0.6);
    EXPECT_LE(s.speed, 1.6);
  }
}

TEST(TrackerSimulator, FingersCloseDuringTheGrasp) {
  const auto subjects = make_subjects(1, 2);
  TrackerSimulator sim(3, {.sensor_noise_m = 0, .hold_noise_m = 0});
  const auto d = sim.demonstrate(subjects[0], api::HumanGrasp::kThumbIndexPinch);
  const auto aperture = [](const api::TrackerSample& s) { return (s.tips[0] - s.tips[1]).norm(); };
  const auto at = [&](double t) {
    for (const auto& s : d.samples)
      if (s.stamp_s >= t) return s;
    return d.samples.back();
  };
  // Thumb and index close to a pinch: the aperture shrinks by more than half.
  EXPECT_LT(aperture(at(d.closed_s)), 0.5 * aperture(at(0.0)));
}

}  // namespace
}  // namespace pbd::sim
