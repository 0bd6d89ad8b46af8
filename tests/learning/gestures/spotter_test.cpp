// Glove features and gesture spotting on simulated gloves (seeded, trained on
// training subjects, checked on a held-out subject).

#include "pbd/learning/gestures/spotter.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "pbd/learning/gestures/spotter_training.hpp"
#include "pbd/sim/devices/glove.hpp"

namespace pbd::learning {
namespace {

api::GloveSample sample(double t, const Eigen::Vector3d& p, const Eigen::Vector3d& euler) {
  api::GloveSample s;
  s.stamp_s = t;
  s.joints.setConstant(0.2);
  s.position = p;
  s.euler = euler;
  return s;
}

TEST(GloveFeatures, VelocityIsInThePreviousHandFrame) {
  GloveFeatureExtractor fx(api::Hand::kRight);
  GloveFeature f;
  // The hand is yawed by 90 degrees and moves along world x: in its own
  // frame that is along -y.
  const Eigen::Vector3d yaw90(0, 0, M_PI / 2);
  EXPECT_EQ(fx.push(sample(0.0, Eigen::Vector3d(0, 0, 0), yaw90), f), FeatureStatus::kWarmup);
  ASSERT_EQ(fx.push(sample(0.1, Eigen::Vector3d(0.05, 0, 0), yaw90), f), FeatureStatus::kFeature);
  EXPECT_NEAR(f(18), 0.0, 1e-12);
  EXPECT_NEAR(f(19), -0.5, 1e-12);  // m/s
  EXPECT_NEAR(f(20), 0.0, 1e-12);
  EXPECT_NEAR(f(0), 0.2, 1e-12);
  // Turning about the hand's own x axis by 0.1 rad in 0.1 s: 1 rad/s.
  ASSERT_EQ(fx.push(sample(0.2, Eigen::Vector3d(0.05, 0, 0), Eigen::Vector3d(0.1, 0, M_PI / 2)), f),
            FeatureStatus::kFeature);
  EXPECT_NEAR(f(21), 1.0, 1e-9);
  EXPECT_NEAR(f(22), 0.0, 1e-9);
  // Delta of the velocity: from -0.5 to 0 m/s along y in 0.1 s.
  EXPECT_NEAR(f(24 + 19), 5.0, 1e-9);
}

TEST(GloveFeatures, TheLeftHandIsTheMirrorImageOfTheRight) {
  // The right hand moves right and turns its wrist (about the forearm, y)
  // one way; the left hand makes the mirror-image motion: it moves left and
  // turns the other way. Both must give the same features.
  GloveFeatureExtractor right(api::Hand::kRight), left(api::Hand::kLeft);
  GloveFeature fr, fl;
  const Eigen::Vector3d z = Eigen::Vector3d::Zero();
  (void)right.push(sample(0.0, z, z), fr);
  (void)left.push(sample(0.0, z, z), fl);
  for (int k = 1; k <= 3; ++k) {
    const double t = 0.1 * k;
    ASSERT_EQ(right.push(sample(t, Eigen::Vector3d(0.02 * k, 0.01 * k, 0.0),
                                Eigen::Vector3d(0, 0.1 * k, 0.05 * k)),
                         fr),
              FeatureStatus::kFeature);
    ASSERT_EQ(left.push(sample(t, Eigen::Vector3d(-0.02 * k, 0.01 * k, 0.0),
                               Eigen::Vector3d(0, -0.1 * k, -0.05 * k)),
                        fl),
              FeatureStatus::kFeature);
    for (int d = 0; d < kGloveFeatureDims; ++d)
      EXPECT_NEAR(fl(d), fr(d), 1e-9) << "dimension " << d << " at " << t;
  }
  EXPECT_GT(fr(18), 0.1);  // the motion was not trivially zero
  EXPECT_GT(fr(22), 0.5);
}

TEST(GloveFeatures, BadSamplesAreSkippedAndCounted) {
  GloveFeatureExtractor fx(api::Hand::kLeft, 0.25);
  GloveFeature f;
  const Eigen::Vector3d z = Eigen::Vector3d::Zero();
  (void)fx.push(sample(0.0, z, z), f);
  auto bad = sample(0.033, z, z);
  bad.joints(4) = std::nan("");
  EXPECT_EQ(fx.push(bad, f), FeatureStatus::kRejected);
  EXPECT_EQ(fx.push(sample(-1.0, z, z), f), FeatureStatus::kRejected);  // backwards
  EXPECT_EQ(fx.push(sample(0.066, z, z), f), FeatureStatus::kFeature);  // goes on
  EXPECT_EQ(fx.rejected(), 2u);
  EXPECT_EQ(fx.push(sample(5.0, z, z), f), FeatureStatus::kWarmup);  // a jump restarts
  EXPECT_EQ(fx.resets(), 1u);
}

class Spotting : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto subjects = sim::make_glove_subjects(5, 31);
    sim::GloveSimulator simulator(32);
    std::vector<SpotterUtterance> train;
    for (int s = 0; s < 4; ++s) {
      for (int g = 0; g < api::kGestureCount; ++g) {
        const auto rec =
            simulator.isolated(subjects[static_cast<std::size_t>(s)], static_cast<api::Gesture>(g));
        for (auto& u : label(rec)) train.push_back(std::move(u));
      }
    }
    network() = std::make_unique<GestureNetwork>(
        train_spotter_primitives(train, {.embedded_iterations = 4}));
    held_out() = simulator.record(subjects[4], 60.0);
  }
  // Right-hand utterances of a recording, labelled from its ground truth.
  static std::vector<SpotterUtterance> label(const sim::GloveRecording& rec) {
    std::vector<LabelSpan> spans;
    for (const auto& s : rec.segments) {
      if (s.hand == api::Hand::kRight)
        spans.push_back({s.start_s, s.end_s, std::string(sim::to_string(s.primitive))});
    }
    return label_utterances(rec.samples[1], api::Hand::kRight, spans);
  }
  static std::unique_ptr<GestureNetwork>& network() {
    static std::unique_ptr<GestureNetwork> n;
    return n;
  }
  static sim::GloveRecording& held_out() {
    static sim::GloveRecording r;
    return r;
  }
};

TEST_F(Spotting, StreamingDecoderAgreesWithOfflineViterbi) {
  std::vector<GloveFeature> f;
  std::vector<double> st;
  glove_features(held_out().samples[1], api::Hand::kRight, f, st);
  const auto offline = spot_offline(*network(), api::Hand::kRight, f, st);
  // With a lag longer than the stream, the decoder decides only at the end:
  // it must find exactly Viterbi's path.
  StreamingSpotter unbounded(*network(), api::Hand::kRight, 1 << 30);
  std::vector<SpottedGesture> all;
  for (std::size_t t = 0; t < f.size(); ++t) unbounded.push(f[t], st[t], all);
  EXPECT_TRUE(all.empty()) << "nothing decided before the end";
  unbounded.finish(all);
  ASSERT_EQ(all.size(), offline.size());
  ASSERT_GT(all.size(), 5u);
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(all[i].gesture, offline[i].gesture) << i;
    EXPECT_DOUBLE_EQ(all[i].start_s, offline[i].start_s) << i;
    EXPECT_DOUBLE_EQ(all[i].end_s, offline[i].end_s) << i;
  }
  // With the bounded lag, each gesture is decided at most 15 frames after it
  // ends, and the decisions still follow Viterbi's path almost everywhere.
  StreamingSpotter lagged(*network(), api::Hand::kRight, 15);
  std::vector<SpottedGesture> live;
  std::size_t agree = 0;
  for (std::size_t t = 0; t < f.size(); ++t) {
    const std::size_t before = live.size();
    lagged.push(f[t], st[t], live);
    for (std::size_t k = before; k < live.size(); ++k) {
      EXPECT_LE(st[t] - live[k].end_s, 16.0 / 30 + 0.05)
          << "decided late";  // 15 frames (+ a dropped sample)
    }
  }
  lagged.finish(live);
  for (const auto& g : live) {
    for (const auto& o : offline)
      agree += (o.gesture == g.gesture && std::abs(o.start_s - g.start_s) < 1e-9) ? 1 : 0;
  }
  EXPECT_GE(agree, offline.size() * 9 / 10);
}

TEST_F(Spotting, DecisionsAreFinalAndNeverOverlap) {
  // With a short lag the best path is often revised after a decision; a
  // gesture already reported must not come again (nor a revised one over
  // the same frames): one hand does one gesture at a time.
  std::vector<GloveFeature> f;
  std::vector<double> st;
  glove_features(held_out().samples[1], api::Hand::kRight, f, st);
  for (int lag : {1, 3, 8}) {
    StreamingSpotter s(*network(), api::Hand::kRight, lag);
    std::vector<SpottedGesture> live;
    for (std::size_t t = 0; t < f.size(); ++t) s.push(f[t], st[t], live);
    s.finish(live);
    ASSERT_GT(live.size(), 5u);
    for (std::size_t i = 1; i < live.size(); ++i) {
      EXPECT_GT(live[i].start_s, live[i - 1].end_s)
          << "lag " << lag << ": gesture " << i << " overlaps the one before";
    }
  }
}

TEST_F(Spotting, FindsMostGesturesOfAHeldOutSubject) {
  std::vector<SpottedGesture> found;
  for (int h = 0; h < 2; ++h) {
    std::vector<GloveFeature> f;
    std::vector<double> st;
    glove_features(held_out().samples[static_cast<std::size_t>(h)], static_cast<api::Hand>(h), f,
                   st);
    StreamingSpotter s(*network(), static_cast<api::Hand>(h));
    for (std::size_t t = 0; t < f.size(); ++t) s.push(f[t], st[t], found);
    s.finish(found);
  }
  int hits = 0;
  for (const auto& truth : held_out().gestures) {
    for (const auto& d : found) {
      if (d.hand == truth.hand && d.gesture == truth.gesture && d.start_s <= truth.end_s &&
          d.end_s >= truth.start_s) {
        ++hits;
        break;
      }
    }
  }
  // A regression guard; the figures of merit are pbd-eval's.
  EXPECT_GT(hits, static_cast<int>(held_out().gestures.size()) / 2)
      << hits << " of " << held_out().gestures.size();
}

TEST_F(Spotting, BadFramesAreSkippedCountedAndDecodingGoesOn) {
  std::vector<GloveFeature> f;
  std::vector<double> st;
  glove_features(held_out().samples[1], api::Hand::kRight, f, st);
  StreamingSpotter clean(*network(), api::Hand::kRight);
  StreamingSpotter dirty(*network(), api::Hand::kRight);
  std::vector<SpottedGesture> a, b;
  GloveFeature nan_frame = f[0];
  nan_frame(7) = std::nan("");
  for (std::size_t t = 0; t < f.size(); ++t) {
    clean.push(f[t], st[t], a);
    dirty.push(f[t], st[t], b);
    if (t % 97 == 5) {
      dirty.push(nan_frame, st[t] + 0.001, b);
      dirty.push(f[t], st[t] - 1.0, b);  // stamp going backwards
    }
  }
  clean.finish(a);
  dirty.finish(b);
  EXPECT_EQ(dirty.rejected(), 2 * ((f.size() - 6) / 97 + 1));
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].gesture, b[i].gesture);
}

TEST_F(Spotting, BoundaryCorrectionIsFitByMedianAndAppliedToEveryReport) {
  using api::Gesture;
  using api::Hand;
  // Decoded starts 0.2 s late and ends 0.1 s early, one far-off outlier.
  const std::vector<SpottedGesture> truth = {{Hand::kRight, Gesture::kPour, 1.0, 2.0, 0},
                                             {Hand::kRight, Gesture::kPour, 5.0, 6.0, 0},
                                             {Hand::kRight, Gesture::kPour, 9.0, 10.0, 0},
                                             {Hand::kLeft, Gesture::kRelease, 3.0, 3.5, 0}};
  const std::vector<SpottedGesture> found = {
      {Hand::kRight, Gesture::kPour, 1.2, 1.9, 0},
      {Hand::kRight, Gesture::kPour, 5.2, 5.9, 0},
      {Hand::kRight, Gesture::kPour, 9.2, 12.0, 0},
      {Hand::kRight, Gesture::kRelease, 3.0, 3.5, 0}};  // other hand
  const auto pairs = match_gestures(truth, found);
  ASSERT_EQ(pairs.size(), 3u);
  const BoundaryCorrection c = fit_boundary_correction(truth, found);
  EXPECT_NEAR(c.start_s[static_cast<std::size_t>(Gesture::kPour)], -0.2, 1e-9);
  EXPECT_NEAR(c.end_s[static_cast<std::size_t>(Gesture::kPour)], 0.1, 1e-9);
  EXPECT_EQ(c.start_s[static_cast<std::size_t>(Gesture::kRelease)], 0.0);  // not matched: no shift

  // A network built with a correction reports every gesture shifted by it.
  std::vector<GloveFeature> f;
  std::vector<double> st;
  glove_features(held_out().samples[1], api::Hand::kRight, f, st);
  NetworkOptions shifted;
  for (std::size_t g = 0; g < shifted.boundaries.start_s.size(); ++g) {
    shifted.boundaries.start_s[g] = -0.1 * static_cast<double>(g + 1);
    shifted.boundaries.end_s[g] = 0.05;
  }
  const GestureNetwork corrected(network()->primitives(), shifted);
  const auto plain = spot_offline(*network(), api::Hand::kRight, f, st);
  const auto moved = spot_offline(corrected, api::Hand::kRight, f, st);
  ASSERT_EQ(plain.size(), moved.size());
  ASSERT_FALSE(plain.empty());
  for (std::size_t i = 0; i < plain.size(); ++i) {
    const auto g = static_cast<std::size_t>(plain[i].gesture);
    EXPECT_NEAR(moved[i].start_s - plain[i].start_s, shifted.boundaries.start_s[g], 1e-9);
    EXPECT_NEAR(moved[i].end_s - plain[i].end_s, 0.05, 1e-9);
  }
}

TEST(LabelUtterances, LabelsFramesAndCutsAtLabelBoundaries) {
  std::vector<api::GloveSample> samples;
  for (int i = 0; i < 91; ++i)
    samples.push_back(sample(i / 30.0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
  // Frames start at the second sample (the first only warms the extractor).
  const std::vector<LabelSpan> spans = {
      {0.0, 1.0, "gb"}, {1.0 + 1 / 30.0, 2.0, "cls"}, {2.0 + 1 / 30.0, 3.0, "gb"}};
  const auto whole = label_utterances(samples, api::Hand::kRight, spans, 1000);
  ASSERT_EQ(whole.size(), 1u);
  EXPECT_EQ(whole[0].labels, (std::vector<std::string>{"gb", "cls", "gb"}));
  EXPECT_EQ(whole[0].features.cols(), 90);
  EXPECT_EQ(whole[0].spans[0], (std::pair<int, int>{0, 29}));
  EXPECT_EQ(whole[0].spans[1], (std::pair<int, int>{30, 59}));
  const auto cut = label_utterances(samples, api::Hand::kRight, spans, 60);
  ASSERT_EQ(cut.size(), 2u);
  EXPECT_EQ(cut[0].labels, (std::vector<std::string>{"gb", "cls"}));
  EXPECT_EQ(cut[1].labels, (std::vector<std::string>{"gb"}));
  EXPECT_EQ(cut[1].spans[0], (std::pair<int, int>{0, 29}));
}

TEST(GestureNetworkTest, MissingPrimitiveIsNamed) {
  std::vector<NamedHmm<DiagGmmEmission>> none = {
      {"cls", {left_right(5), DiagGmmEmission(5, 1, kGloveFeatureDims)}}};
  try {
    GestureNetwork n(none);
    FAIL();
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.value(), "sp");
  }
}

TEST(HandOvers, CombineAHandOverWithTheOtherHandsPrecisionGrasp) {
  const std::vector<SpottedGesture> g = {
      {api::Hand::kRight, api::Gesture::kHandOver, 10.0, 11.5, 0},
      {api::Hand::kLeft, api::Gesture::kPrecisionGrasp, 11.0, 11.7, 0},
      {api::Hand::kLeft, api::Gesture::kHandOver, 30.0, 31.0, 0},  // nobody takes it
  };
  const auto ho = combine_hand_overs(g);
  ASSERT_EQ(ho.size(), 1u);
  EXPECT_EQ(ho[0].giver, api::Hand::kRight);
  EXPECT_DOUBLE_EQ(ho[0].end_s, 11.7);
}

}  // namespace
}  // namespace pbd::learning
