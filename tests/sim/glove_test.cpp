#include "pbd/sim/glove.hpp"

#include <gtest/gtest.h>

#include <map>

namespace pbd::sim {
namespace {

TEST(GloveSimulator, MinutesOfBothHandsWithEveryGestureAndHandOvers) {
  const auto subjects = make_glove_subjects(3, 5);
  GloveSimulator sim(6);
  const GloveRecording rec = sim.record(subjects[1], 240.0);
  std::map<api::Gesture, int> count;
  for (const auto& g : rec.gestures) ++count[g.gesture];
  for (int g = 0; g < api::kGestureCount; ++g) {
    EXPECT_GT(count[static_cast<api::Gesture>(g)], 0) << api::to_string(static_cast<api::Gesture>(g));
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
      found = found || (g.hand == ho.giver && g.gesture == api::Gesture::kHandOver && g.start_s >= ho.start_s - 1e-9 &&
                        g.end_s <= ho.end_s + 1.0);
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
