#include "pbd/perception/objects/object_recognition.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "objects_eval.hpp"
#include "pbd/perception/error/error.hpp"

namespace pbd::perception {
namespace {

api::ObjectModel model(const std::string& label, int hue_bin, std::vector<double> cch) {
  api::ObjectModel m;
  m.label = label;
  m.hue_histogram[static_cast<std::size_t>(hue_bin)] = 1.0;
  m.cch.counts = std::move(cch);
  return m;
}

TEST(ObjectRecogniser, RanksByMeanSquareDistanceAndAnswersUnknownWhenFar) {
  ObjectRecogniser r(RecognitionOptions{1.0, 1.0, 0.05, 1.2});
  r.add_view(model("red", 0, {1, 0, 0, 0}));
  r.add_view(model("green", 4, {0, 0, 0, 1}));
  r.add_view(model("green", 4, {0, 0, 0.2, 0.8}));  // averaged with the first green view
  ASSERT_EQ(r.models().size(), 2U);
  EXPECT_NEAR(r.models()[1].cch.counts[2], 0.1, 1e-12);
  const auto a = r.recognise(model("", 0, {0.9, 0.1, 0, 0}));
  EXPECT_EQ(a.label, "red");
  ASSERT_EQ(a.ranked.size(), 2U);
  EXPECT_LT(a.ranked[0].distance, a.ranked[1].distance);
  EXPECT_EQ(a.ranked[1].label, "green");
  // Blue: far from both.
  EXPECT_EQ(r.recognise(model("", 8, {0, 0.5, 0.5, 0})).label, kUnknownLabel);
  // Half way between red and green: no clear winner.
  api::ObjectModel mid = model("", 0, {0.5, 0, 0.05, 0.45});
  mid.hue_histogram[0] = 0.5;
  mid.hue_histogram[4] = 0.5;
  ObjectRecogniser lax(RecognitionOptions{1.0, 1.0, 10.0, 1.2});
  lax.add_view(r.models()[0]);
  lax.add_view(r.models()[1]);
  EXPECT_EQ(lax.recognise(mid).label, kUnknownLabel);
  EXPECT_THROW(ObjectRecogniser(RecognitionOptions{1, 1, -1, 1.2}), PerceptionError);
  EXPECT_THROW(r.add_view(model("", 0, {1, 0, 0, 0})), PerceptionError);
  EXPECT_THROW((void)r.recognise(model("", 0, {1, 0, 0, 0, 0})), PerceptionError);
  EXPECT_THROW((void)ObjectRecogniser().recognise(model("", 0, {1, 0, 0, 0})), PerceptionError);
}

TEST(ObjectRecogniser, TheShapeHistogramTellsApartObjectsOfOneColour) {
  // Two labels of the same colour; their shape histograms (likelihoods, m,
  // over two templates) differ: each one's template fits it best.
  auto shaped = [](const std::string& label, std::vector<double> shape) {
    auto m = model(label, 3, {0.5, 0.5});
    m.shape_histogram = std::move(shape);
    m.shape_templates = {"box", "can"};
    return m;
  };
  RecognitionOptions o{1.0, 1.0, 0.05, 1.2};
  o.shape_weight = 1.0;
  ObjectRecogniser r(o);
  r.add_view(shaped("box", {0.004, 0.020}));
  r.add_view(shaped("box", {0.006, 0.024}));  // averaged: {0.005, 0.022}
  r.add_view(model("box", 3, {0.5, 0.5}));    // no depth: counts for the colour only
  r.add_view(shaped("can", {0.018, 0.005}));
  ASSERT_EQ(r.models().size(), 2U);
  EXPECT_NEAR(r.models()[0].shape_histogram[0], 0.005, 1e-12);
  EXPECT_NEAR(r.models()[0].shape_histogram[1], 0.022, 1e-12);
  // The shape term: likelihood differences over shape_scale_m, squared, mean over the templates.
  const double d = model_distance(shaped("", {0.005, 0.022}), r.models()[1], o);
  EXPECT_NEAR(d, 0.5 * (std::pow(0.013 / 0.045, 2) + std::pow(0.017 / 0.045, 2)), 1e-12);
  EXPECT_EQ(r.recognise(shaped("", {0.006, 0.019})).label, "box");
  EXPECT_EQ(r.recognise(shaped("", {0.017, 0.007})).label, "can");
  // Without a shape histogram, or with weight 0, only the colour counts: a tie.
  const auto no_depth = r.recognise(model("", 3, {0.5, 0.5}));
  EXPECT_DOUBLE_EQ(no_depth.ranked[0].distance, no_depth.ranked[1].distance);
  o.shape_weight = 0;
  r.set_options(o);
  const auto colour_only = r.recognise(shaped("", {0.006, 0.019}));
  EXPECT_DOUBLE_EQ(colour_only.ranked[0].distance, colour_only.ranked[1].distance);
  EXPECT_THROW((void)model_distance(shaped("", {0.1}), r.models()[1]), PerceptionError);
  EXPECT_THROW(r.add_view(shaped("can", {0.1, 0.2, 0.3})), PerceptionError);
  o.shape_scale_m = 0;
  EXPECT_THROW(r.set_options(o), PerceptionError);
}

// Held-out rendered scenes (clutter, a hand over half of them): recognition
// errors and leave-one-label-out "unknown"s, localisation through eq. 4.
TEST(ObjectEvaluation, RecognisesAndLocalisesHeldOutObjects) {
  eval::ObjectEvalOptions o;
  o.train_scenes = 24;
  o.test_scenes = 20;
  const auto r = eval::evaluate_objects(o);
  ASSERT_GT(r.test_views, 40);
  const auto q = eval::quantiles(r.localisation_error_mm);
  std::printf(
      "views %d: correct %d, wrong %d, unknown %d; novel %d, wrongly labelled %d; localisation "
      "median %.1f p90 %.1f max %.1f mm, %.0f %% within 20 mm\n",
      r.test_views, r.correct, r.wrong, r.unknown, r.novel_views, r.novel_wrong, q[0], q[1], q[2],
      100 * r.localised_within(20));
  EXPECT_LE(r.error_rate(), 0.02);
  EXPECT_LE(r.unknown_rate(), 0.1);
  // Colour alone cannot tell a missing white-and-blue pack from the plate:
  // leave-one-label-out views are often given the look-alike's label.
  EXPECT_LE(static_cast<double>(r.novel_wrong) / r.novel_views, 0.3);
  // In the stereo regions with template matching: far better than the
  // whole image's votes through eq. 4 (the baseline, measured alongside).
  EXPECT_LT(q[0], 10.0);
  EXPECT_GT(r.localised_within(20), 0.8);
  EXPECT_GT(r.localised_within(20),
            eval::ObjectEvalResult::fraction_within(r.image_localisation_error_mm, 20) + 0.1);
  EXPECT_GT(r.from_region, r.test_views / 2);
  // Eq. 4 maps the image of the true mid-height centre back onto it.
  EXPECT_LT(eval::quantiles(r.homography_error_mm)[2], 1e-3);
  // Regions of the stereo pipeline (not ground-truth masks).
  std::printf("stereo regions %d: correct %d, wrong %d, unknown %d; unmatched %d, labelled %d\n",
              r.region_views, r.region_correct, r.region_wrong, r.region_unknown,
              r.region_unmatched, r.region_unmatched_labelled);
  ASSERT_GT(r.region_views, 30);
  EXPECT_LE(static_cast<double>(r.region_wrong) / r.region_views, 0.05);
  EXPECT_GE(static_cast<double>(r.region_correct) / r.region_views, 0.6);
}

}  // namespace
}  // namespace pbd::perception
