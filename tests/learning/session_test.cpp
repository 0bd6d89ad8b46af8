// The online session learner against the batch pipeline it must agree with
// (spot each whole stream, build the rough model, attach, abstract), on a
// scripted pour and table setting by a subject the committed spotter
// (data/models/spotter.hmm, trained on other simulated subjects) never saw.

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include <nlohmann/json.hpp>

#include "pbd/api/error.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/learning/session.hpp"
#include "pbd/learning/spotter_training.hpp"
#include "pbd/sim/task_script.hpp"

namespace {

using namespace pbd;

const learning::GestureNetwork& network() {
  static const learning::GestureNetwork net = [] {
    auto m = learning::load_spotter(std::string(PBD_DATA_DIR) + "/models/spotter.hmm");
    return learning::GestureNetwork(std::move(m.primitives), m.network);
  }();
  return net;
}

// Glove samples of both hands in device-time order, as pbd-devices plays them.
std::vector<std::pair<api::Hand, const api::GloveSample*>> merged(const sim::TaskRecording& rec) {
  std::vector<std::pair<api::Hand, const api::GloveSample*>> out;
  for (int h = 0; h < 2; ++h) {
    for (const auto& s : rec.glove.samples[static_cast<std::size_t>(h)]) out.emplace_back(static_cast<api::Hand>(h), &s);
  }
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.second->stamp_s < b.second->stamp_s; });
  return out;
}

class SessionTest : public ::testing::TestWithParam<int> {};

TEST_P(SessionTest, OnlineLearningAgreesWithTheBatchPipelineAndAsksBeforeTheFramesAreOld) {
  std::mt19937_64 rng(4242);
  const auto subjects = sim::make_glove_subjects(1, 777);  // not a training subject
  sim::GloveSimulator simulator(778);
  const auto script = GetParam() == 0 ? sim::pour_script(rng) : sim::table_setting_script(rng);
  const auto rec = sim::perform(simulator, subjects[0], script);

  learning::SessionOptions options;
  options.rough.world_to_table = sim::world_to_table();
  learning::SessionLearner learner(network(), options);
  std::vector<learning::AttentionRequest> requests;
  double latest_lag_s = 0;
  for (const auto& [hand, sample] : merged(rec)) {
    const std::size_t before = requests.size();
    learner.push(hand, *sample, requests);
    for (std::size_t i = before; i < requests.size(); ++i) {
      // Asked while streaming, after the AP's moment: how far back perception must look.
      EXPECT_LT(requests[i].ap.stamp_s, sample->stamp_s);
      latest_lag_s = std::max(latest_lag_s, sample->stamp_s - requests[i].ap.stamp_s);
    }
  }
  const std::size_t online = requests.size();
  learner.finish(requests);
  ASSERT_GT(requests.size(), 0u);
  // The gestures that end the demonstration may only be decided at the end.
  EXPECT_GE(online + 2, requests.size());
  // Within a 10 s ring buffer of frames.
  EXPECT_LT(latest_lag_s, 10.0);
  for (std::size_t i = 0; i < requests.size(); ++i) {
    EXPECT_EQ(requests[i].index, static_cast<int>(i));
    EXPECT_EQ(requests[i].ap.kind, api::AttentionKind::kBeforeGrasp);
  }
  EXPECT_EQ(learner.unanswered().size(), requests.size());
  for (const auto& r : requests) learner.set_object(r.index, rec.seen_at(r.ap.stamp_s, r.ap.position));
  EXPECT_TRUE(learner.unanswered().empty());
  const api::Provenance prov{"demo", std::chrono::system_clock::time_point{}, "subject", "test"};
  learning::AttachReport report;
  const auto online_model = learner.build("demo", prov, &report);
  EXPECT_GT(report.recognised, 0);

  // The batch pipeline on the same streams.
  std::vector<learning::SpottedGesture> gestures;
  std::vector<learning::GloveFeature> f;
  std::vector<double> st;
  for (int h = 0; h < 2; ++h) {
    learning::glove_features(rec.glove.samples[static_cast<std::size_t>(h)], static_cast<api::Hand>(h), f, st);
    learning::StreamingSpotter spotter(network(), static_cast<api::Hand>(h), options.latency_frames);
    for (std::size_t t = 0; t < f.size(); ++t) spotter.push(f[t], st[t], gestures);
    spotter.finish(gestures);
  }
  auto batch = learning::build_rough_model(gestures, rec.glove.samples, "demo", prov, options.rough);
  struct Seen final : learning::DetailedAnalysis {
    explicit Seen(const sim::TaskRecording& r) : rec(r) {}
    std::optional<api::ObjectModel> analyse(const api::AttentionPoint& ap) override {
      return rec.seen_at(ap.stamp_s, ap.position);
    }
    const sim::TaskRecording& rec;
  } seen(rec);
  learning::attach_object_models(batch, seen);
  learning::abstract_task(batch);
  EXPECT_EQ(api::to_json(online_model).dump(), api::to_json(batch).dump());

  const auto c = learner.counts();
  EXPECT_EQ(c.samples[0], rec.glove.samples[0].size());
  EXPECT_EQ(c.samples[1], rec.glove.samples[1].size());
  EXPECT_EQ(c.gestures, learner.gestures().size());
  EXPECT_EQ(c.answered, requests.size());
}

INSTANTIATE_TEST_SUITE_P(PourAndTableSetting, SessionTest, ::testing::Values(0, 1));

TEST(SessionLearnerTest, BadSamplesAndAnswersAreRefusedByName) {
  learning::SessionLearner learner(network(), {});
  std::vector<learning::AttentionRequest> out;
  api::GloveSample s;
  s.joints.setZero();
  s.position.setZero();
  s.euler.setZero();
  s.stamp_s = 1.0;
  learner.push(api::Hand::kLeft, s, out);
  learner.push(api::Hand::kLeft, s, out);  // same stamp: refused, counted
  s.stamp_s = 2.0;
  s.position.x() = std::nan("");
  learner.push(api::Hand::kLeft, s, out);
  EXPECT_EQ(learner.counts().rejected[0], 2u);
  EXPECT_EQ(learner.counts().samples[0], 3u);
  try {
    learner.set_object(0, std::nullopt);
    FAIL() << "an answer to an AP never requested was accepted";
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "index");
  }
  learner.finish(out);
  EXPECT_THROW(learner.push(api::Hand::kLeft, s, out), std::logic_error);
}

}  // namespace
