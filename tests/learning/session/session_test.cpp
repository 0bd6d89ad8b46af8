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
#include "pbd/bundle/bundle.hpp"
#include "pbd/learning/gestures/spotter_training.hpp"
#include "pbd/learning/session/session.hpp"
#include "pbd/sim/demonstration/demonstration.hpp"
#include "pbd/sim/devices/task_script.hpp"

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
    for (const auto& s : rec.glove.samples[static_cast<std::size_t>(h)])
      out.emplace_back(static_cast<api::Hand>(h), &s);
  }
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
    return a.second->stamp_s < b.second->stamp_s;
  });
  return out;
}

// The committed grasp recogniser (data/models/grasp.json, trained on tracker
// subjects 0-7 of make_subjects(12, 1)).
const learning::GraspRecognizer& grasps() {
  static const learning::GraspRecognizer r =
      learning::GraspRecognizer::load(std::string(PBD_DATA_DIR) + "/models/grasp.json");
  return r;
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
  for (const auto& r : requests)
    learner.set_object(r.index, rec.seen_at(r.ap.stamp_s, r.ap.position));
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
    learning::glove_features(rec.glove.samples[static_cast<std::size_t>(h)],
                             static_cast<api::Hand>(h), f, st);
    learning::StreamingSpotter spotter(network(), static_cast<api::Hand>(h),
                                       options.latency_frames);
    for (std::size_t t = 0; t < f.size(); ++t) spotter.push(f[t], st[t], gestures);
    spotter.finish(gestures);
  }
  auto batch =
      learning::build_rough_model(gestures, rec.glove.samples, "demo", prov, options.rough);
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

// Glove and tracker streams of a demonstration through a session learner
// with the committed grasp recogniser (without `with_tracker`, the glove
// streams alone), APs answered by `rec`'s truth when given.
api::TaskModel learn_with_grasps(const bundle::BundleStreams& streams, bool with_tracker,
                                 const sim::TaskRecording* rec, learning::SessionCounts& counts) {
  learning::SessionOptions options;
  options.rough.world_to_table = sim::world_to_table();
  learning::SessionLearner learner(network(), options, &grasps());
  std::vector<learning::AttentionRequest> requests;
  for (const auto& item : bundle::playback_order(streams, {})) {
    const auto h = static_cast<std::size_t>(item.hand);
    if (item.kind == bundle::PlaybackKind::kGlove)
      learner.push(item.hand, streams.glove[h][item.index], requests);
    if (item.kind == bundle::PlaybackKind::kTracker && with_tracker) {
      learner.push_tracker(item.hand, (*streams.tracker)[h][item.index]);
    }
  }
  learner.finish(requests);
  if (rec != nullptr) {
    for (const auto& r : requests)
      learner.set_object(r.index, rec->seen_at(r.ap.stamp_s, r.ap.position));
  }
  counts = learner.counts();
  return learner.build("demo",
                       {"demo", std::chrono::system_clock::time_point{}, "subject", "test"});
}

// Every grasp of the truth's tracker_grasps is an action of `model` (its
// hand's object-taking action over the closing) with the truth's robot grasp.
void expect_true_robot_grasps(const api::TaskModel& model, const nlohmann::json& truth) {
  const auto hands = learning::acting_hands(model);
  for (const auto& g : truth) {
    SCOPED_TRACE(g.dump());
    const auto hand = g.at("hand") == "left" ? api::Hand::kLeft : api::Hand::kRight;
    const double closing = g.at("closing_s").get<double>();
    const api::HandAction* found = nullptr;
    for (std::size_t i = 0; i < model.actions.size(); ++i) {
      const auto& a = model.actions[i];
      const auto& t = a.time_stamp.value;
      if (hands[i] == hand && learning::takes_object(a.action_symbol.value) &&
          t.start_s < closing + 0.5 && t.stop_s > closing - 0.5) {
        found = &a;
      }
    }
    ASSERT_NE(found, nullptr) << "no learned action took the object";
    ASSERT_TRUE(found->robot_grasp.has_value());
    EXPECT_EQ(api::to_string(*found->robot_grasp), g.at("robot_grasp").get<std::string>());
  }
}

// With the tracker stream of a simulated demonstration by held-out glove and
// tracker subjects (seed 2024: subject 0 of make_glove_subjects(4, 2024) and
// of make_subjects(4, 2024); the committed models train on seed 1), every
// grasp of the truth is an action of the learned model with the truth's
// robot grasp (Table I: plate, rice, soda wrap; cup precision; orange
// sphere), and the abstract steps carry them. Without the tracker stream
// the same gestures give the same model without robot grasps.
class SessionGraspTest : public ::testing::TestWithParam<std::string> {};

TEST_P(SessionGraspTest, LearnedActionsGetTheTrueRobotGrasps) {
  const std::uint64_t seed = 2024;
  const sim::TaskRecording rec = sim::simulate_demonstration(GetParam(), seed);
  sim::DemonstrationRenderOptions ro;
  ro.fps = 1;
  ro.tracker_seed = seed;
  const sim::DemonstrationRenderer renderer(rec, ro);
  const bundle::BundleStreams streams = renderer.streams();
  ASSERT_TRUE(streams.tracker.has_value());
  const auto truth =
      nlohmann::json::parse(renderer.info("t", GetParam()).truth_json).at("tracker_grasps");
  ASSERT_GE(truth.size(), 2u);

  learning::SessionCounts counts;
  const api::TaskModel model = learn_with_grasps(streams, true, &rec, counts);
  EXPECT_EQ(counts.tracker_samples[0], (*streams.tracker)[0].size());
  EXPECT_EQ(counts.tracker_rejected[0] + counts.tracker_rejected[1], 0u);
  EXPECT_EQ(counts.grasps_unrecognised, 0u);
  expect_true_robot_grasps(model, truth);
  // The steps carry the grasps to the planner (TaskStep::grasp).
  std::map<std::string, std::string> step_grasp;
  for (const auto& st : model.steps) {
    const auto* o = model.find_object(st.object);
    ASSERT_NE(o, nullptr);
    ASSERT_TRUE(st.grasp.has_value()) << o->label;
    step_grasp[o->label] = std::string(api::to_string(*st.grasp));
  }
  for (const auto& g : truth) {
    if (step_grasp.count(g.at("object").get<std::string>()) != 0) {
      EXPECT_EQ(step_grasp.at(g.at("object").get<std::string>()),
                g.at("robot_grasp").get<std::string>());
    }
  }
  EXPECT_EQ(step_grasp.size(), truth.size()) << ::testing::PrintToString(step_grasp);

  // No tracker stream: the same actions, no robot grasps.
  const api::TaskModel plain = learn_with_grasps(streams, false, &rec, counts);
  ASSERT_EQ(plain.actions.size(), model.actions.size());
  for (std::size_t i = 0; i < plain.actions.size(); ++i) {
    EXPECT_FALSE(plain.actions[i].robot_grasp.has_value());
    EXPECT_EQ(plain.actions[i].action_symbol.value, model.actions[i].action_symbol.value);
  }
  EXPECT_EQ(counts.tracker_samples[0] + counts.tracker_samples[1], 0u);
  EXPECT_EQ(counts.grasps_recognised, 0u);
  EXPECT_EQ(counts.grasps_unrecognised, counts.attention_points);
}

INSTANTIATE_TEST_SUITE_P(PourAndTableSetting, SessionGraspTest, ::testing::Values("pour", "table"));

// The bundled demonstrations (data/bundles, tracker subject of seed 901):
// the truth's robot grasps, from the streams as pbd-devices plays them.
TEST(SessionGraspBundles, TheBundledDemonstrationsGetTheirTrueRobotGrasps) {
  for (const char* name : {"pour", "table-setting"}) {
    SCOPED_TRACE(name);
    const bundle::BundleReader bundle(std::string(PBD_DATA_DIR) + "/bundles/" + name);
    ASSERT_TRUE(bundle.streams().tracker.has_value());
    const auto truth =
        nlohmann::json::parse(bundle.manifest().json).at("truth").at("tracker_grasps");
    learning::SessionCounts counts;
    expect_true_robot_grasps(learn_with_grasps(bundle.streams(), true, nullptr, counts), truth);
    EXPECT_EQ(counts.grasps_recognised, truth.size());
  }
}

TEST(SessionLearnerTest, BadTrackerSamplesAreCountedAndDropped) {
  learning::SessionLearner learner(network(), {}, &grasps());
  api::TrackerSample t;
  t.stamp_s = 0.5;
  t.reference_position = Eigen::Vector3d(0, 0.4, 0.1);
  t.reference_euler.setZero();
  t.tips = {Eigen::Vector3d(0.05, 0.5, 0.1), Eigen::Vector3d(0.0, 0.55, 0.1),
            Eigen::Vector3d(-0.05, 0.5, 0.1)};
  learner.push_tracker(api::Hand::kRight, t);
  learner.push_tracker(api::Hand::kRight, t);  // same stamp
  t.stamp_s = 0.6;
  t.tips[2].y() = std::nan("");
  learner.push_tracker(api::Hand::kRight, t);
  t.tips[2].y() = 0.5;
  t.reference_euler.z() = std::numeric_limits<double>::infinity();
  learner.push_tracker(api::Hand::kRight, t);
  t.reference_euler.z() = 0;
  t.stamp_s = std::nan("");
  learner.push_tracker(api::Hand::kRight, t);
  const auto c = learner.counts();
  EXPECT_EQ(c.tracker_samples[1], 5u);
  EXPECT_EQ(c.tracker_rejected[1], 4u);
  EXPECT_EQ(c.tracker_samples[0], 0u);
  std::vector<learning::AttentionRequest> out;
  learner.finish(out);
  EXPECT_THROW(learner.push_tracker(api::Hand::kLeft, t), std::logic_error);
}

}  // namespace
