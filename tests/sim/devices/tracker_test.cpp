#include "pbd/sim/devices/tracker.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "pbd/api/error.hpp"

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

// follow(): the reference sensor is the glove's hand sensor, with the
// fingers along the glove's y axis; the hand is open before and after a
// grasp and closed while holding.
TEST(TrackerFollow, FollowsTheGloveAndClosesOnlyForTheGrasp) {
  std::vector<api::GloveSample> glove;
  for (int i = 0; i <= 90; ++i) {
    api::GloveSample g;
    g.stamp_s = i / 30.0;
    g.joints.setZero();
    g.position = Eigen::Vector3d(0.1 * g.stamp_s, 0.4, 0.1);
    g.euler = Eigen::Vector3d(0.1, -0.2, 0.3 * g.stamp_s);
    glove.push_back(g);
  }
  FollowedGrasp grasp;
  grasp.grasp = api::HumanGrasp::kLargeWrap;
  grasp.reach_s = 0.2;
  grasp.closing_s = 1.0;
  grasp.closed_s = 1.4;
  grasp.open_s = 2.2;
  grasp.opened_s = 2.6;
  TrackerSimOptions quiet;
  quiet.sensor_noise_m = 0;
  quiet.hold_noise_m = 0;
  TrackerSimulator sim(3, quiet);
  const Subject subject = make_subjects(1, 4)[0];
  const auto s = sim.follow(subject, glove, {grasp}, 3.0);
  ASSERT_EQ(s.size(), 91u);
  const auto aperture = [](const api::TrackerSample& t) { return (t.tips[0] - t.tips[1]).norm(); };
  for (const auto& t : s) {
    const auto& g = glove[static_cast<std::size_t>(std::lround(t.stamp_s * 30))];
    EXPECT_LT((t.reference_position - g.position).norm(), 1e-9);
    const Eigen::Matrix3d world_from_glove =
        (Eigen::AngleAxisd(g.euler.z(), Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(g.euler.y(), Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(g.euler.x(), Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    const Eigen::Matrix3d m = api::tracker_rotation(t.reference_euler);
    EXPECT_LT((m.col(0) - world_from_glove.col(1)).norm(), 1e-9)
        << "fingers along the glove's y at " << t.stamp_s;
    EXPECT_LT((m.col(2) - world_from_glove.col(2)).norm(), 1e-9)
        << "back of the hand up at " << t.stamp_s;
  }
  const double open = aperture(s[5]);
  EXPECT_LT(aperture(s[54]), 0.8 * open) << "closed while holding (1.8 s)";
  EXPECT_NEAR(aperture(s[85]), open, 0.01) << "open again after the release (2.83 s)";
  EXPECT_THROW((void)sim.follow(subject, {}, {}, 1.0), api::InputError);
  EXPECT_THROW((void)sim.follow(subject, glove, {}, 0.0), api::InputError);
}

}  // namespace
}  // namespace pbd::sim
