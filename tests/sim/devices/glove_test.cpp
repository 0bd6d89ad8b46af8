#include "pbd/sim/devices/glove.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>

#include "pbd/api/error.hpp"
#include "pbd/sim/devices/task_script.hpp"

namespace pbd::sim {
namespace {

TEST(GloveSimulator, MinutesOfBothHandsWithEveryGestureAndHandOvers) {
  const auto subjects = make_glove_subjects(3, 5);
  GloveSimulator sim(6);
  const GloveRecording rec = sim.record(subjects[1], 240.0);
  std::map<api::Gesture, int> count;
  for (const auto& g : rec.gestures) ++count[g.gesture];
  for (int g = 0; g < api::kGestureCount; ++g) {
    EXPECT_GT(count[static_cast<api::Gesture>(g)], 0)
        << api::to_string(static_cast<api::Gesture>(g));
  }
  EXPECT_GT(rec.hand_overs.size(), 0u);
  for (int h = 0; h < 2; ++h) {
    const auto& s = rec.samples[static_cast<std::size_t>(h)];
    ASSERT_GT(s.size(), 200u * 30 * 0.9);
    int dropped = 0;
    for (std::size_t i = 1; i < s.size(); ++i) {
      const double dt = s[i].stamp_s - s[i - 1].stamp_s;
      ASSERT_GT(dt, 0);
      if (dt > 1.5 / 30) ++dropped;
    }
    // About 1 % of the samples are lost.
    EXPECT_GT(dropped, 0);
    EXPECT_LT(dropped, static_cast<int>(s.size()) / 30);
  }
  // Segments of one hand tile its stream without overlap.
  for (int h = 0; h < 2; ++h) {
    double last_end = -1;
    for (const auto& seg : rec.segments) {
      if (seg.hand != static_cast<api::Hand>(h)) continue;
      EXPECT_GT(seg.start_s, last_end);
      EXPECT_GE(seg.end_s, seg.start_s - 1e-9);
      last_end = seg.end_s;
    }
  }
  // A hand-over's giver does the hand-over gesture in its span.
  for (const auto& ho : rec.hand_overs) {
    bool found = false;
    for (const auto& g : rec.gestures) {
      found = found || (g.hand == ho.giver && g.gesture == api::Gesture::kHandOver &&
                        g.start_s >= ho.start_s - 1e-9 && g.end_s <= ho.end_s + 1.0);
    }
    EXPECT_TRUE(found) << ho.start_s;
  }
}

TEST(GloveSimulator, DeterministicForASeed) {
  const auto subjects = make_glove_subjects(2, 1);
  GloveSimulator a(3), b(3);
  const auto ra = a.isolated(subjects[0], api::Gesture::kPour);
  const auto rb = b.isolated(subjects[0], api::Gesture::kPour);
  ASSERT_EQ(ra.samples[1].size(), rb.samples[1].size());
  EXPECT_EQ(ra.samples[1].back().joints, rb.samples[1].back().joints);
  ASSERT_EQ(ra.gestures.size(), 1u);
  EXPECT_EQ(ra.gestures[0].gesture, api::Gesture::kPour);
  EXPECT_EQ(gesture_primitives(api::Gesture::kHandOver),
            (std::vector<Primitive>{Primitive::kPrc, Primitive::kForw, Primitive::kSp}));
}

}  // namespace
}  // namespace pbd::sim

namespace {

// A script done twice: twice the gestures and expected steps, and the
// second time each object is taken from where the first put it down.
TEST(TaskScript, RepeatedTakesEachObjectFromWhereTheLastRepetitionPutIt) {
  std::mt19937_64 rng(5);
  const auto once = pbd::sim::pour_script(rng);
  const auto twice = pbd::sim::repeated(once, 2);
  EXPECT_EQ(twice.steps.size(), 2 * once.steps.size());
  EXPECT_EQ(twice.expected.size(), 2 * once.expected.size());
  EXPECT_THROW((void)pbd::sim::repeated(once, 0), pbd::api::InputError);
  pbd::sim::GloveSimulator simulator(6);
  const auto subject = pbd::sim::make_glove_subjects(1, 7)[0];
  const auto rec = pbd::sim::perform(simulator, subject, twice);
  EXPECT_EQ(rec.glove.gestures.size(), twice.steps.size());
  // Each object: at rest, held, put down, held again, put down again.
  for (const auto& track : rec.objects) {
    ASSERT_EQ(track.size(), 5u);
    ASSERT_TRUE(track[2].position && track[4].position);
    EXPECT_FALSE(track[3].position.has_value());
    EXPECT_LT(track[2].from_s, track[3].from_s);
  }
  // The second grasp of the cup closes where the first release put it.
  const auto& cup = rec.objects[0];
  const auto second_grasp = std::find_if(
      rec.glove.gestures.begin() + static_cast<long>(once.steps.size()), rec.glove.gestures.end(),
      [](const auto& g) { return g.gesture == pbd::api::Gesture::kPowerGrasp; });
  ASSERT_NE(second_grasp, rec.glove.gestures.end());
  const auto& left = rec.glove.samples[0];
  const auto at = std::find_if(left.begin(), left.end(),
                               [&](const auto& s) { return s.stamp_s >= second_grasp->end_s; });
  ASSERT_NE(at, left.end());
  const Eigen::Vector3d hand_on_table = at->position - pbd::sim::kTableCentreInWorld;
  EXPECT_LT((hand_on_table.head<2>() - cup[2].position->head<2>()).norm(), 0.05);
}

}  // namespace
