// Task models from gestures: the rough model and its attention points, the
// detailed analysis attaching object models, the abstraction into Table I
// relations, several demonstrations merged, and the whole chain on
// simulated demonstrations of held-out subjects.

#include <gtest/gtest.h>

#include <map>

#include <nlohmann/json.hpp>

#include "pbd/api/error.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/learning/tasks/abstraction.hpp"
#include "pbd/learning/tasks/merge.hpp"
#include "pbd/learning/tasks/rough_model.hpp"
#include "pbd/sim/devices/task_script.hpp"

namespace pbd::learning {
namespace {

using api::ActionHand;
using api::ActionSymbol;
using api::AttentionKind;
using api::Gesture;
using api::Hand;
using api::RelationKind;

// A still-then-moving glove stream: the hand is at `at(t)` (world frame)
// with Euler angles `turn(t)` (zero by default).
std::vector<api::GloveSample> stream(double duration_s,
                                     const std::function<Eigen::Vector3d(double)>& at,
                                     const std::function<Eigen::Vector3d(double)>& turn = nullptr) {
  std::vector<api::GloveSample> out;
  for (double t = 0; t <= duration_s; t += 1.0 / 30) {
    api::GloveSample s;
    s.stamp_s = t;
    s.joints.setZero();
    s.position = at(t);
    s.euler = turn ? turn(t) : Eigen::Vector3d::Zero();
    out.push_back(s);
  }
  return out;
}

// The wrist turning about the forearm axis by 1.2 rad between 3 and 4.5 s, and back after 6 s.
Eigen::Vector3d pouring(double t) {
  const double a = t < 3 ? 0 : t < 4.5 ? 1.2 * (t - 3) / 1.5 : t < 6 ? 1.2 : 0;
  return {0, a, 0};
}

api::Provenance provenance(const std::string& demo) {
  return {demo, std::chrono::system_clock::time_point(std::chrono::seconds(1700000000)),
          "subject-0", "0.1.0"};
}

TEST(RoughModelTest, ActionsPositionsAndAttentionPoints) {
  // Right hand moves along x at 0.1 m/s; left hand stays at (-0.3, 0.4, 0.1).
  const std::array<std::vector<api::GloveSample>, 2> samples = {
      stream(20, [](double) { return Eigen::Vector3d(-0.3, 0.4, 0.1); }),
      stream(20, [](double t) { return Eigen::Vector3d(0.1 * t, 0.4, 0.1); })};
  const std::vector<SpottedGesture> gestures = {
      {Hand::kRight, Gesture::kPowerGrasp, 2.0, 2.5, 0},
      {Hand::kLeft, Gesture::kOkSign, 3.0, 3.5, 0},  // trains the spotter only: not an action
      {Hand::kRight, Gesture::kRelease, 6.0, 6.4, 0},
      {Hand::kLeft, Gesture::kPour, 8.0, 9.0, 0},
  };
  RoughModelOptions options;
  options.world_to_table.translation() = Eigen::Vector3d(0, -0.4, 0);
  const auto m = build_rough_model(gestures, samples, "demo-model", provenance("demo-1"), options);
  api::validate(m);
  ASSERT_EQ(m.actions.size(), 3U);
  EXPECT_EQ(m.actions[0].action_symbol.value, ActionSymbol::kPowerGrasp);
  EXPECT_EQ(m.actions[0].hand.value, ActionHand::kRight);
  EXPECT_DOUBLE_EQ(m.actions[0].time_stamp.value.start_s, 2.0);
  EXPECT_DOUBLE_EQ(m.actions[0].time_stamp.value.stop_s, 2.5);
  // Where the hand closed (t = 2.5 s: x = 0.25), in the table frame.
  EXPECT_NEAR(m.actions[0].position.value.x(), 0.25, 1e-9);
  EXPECT_NEAR(m.actions[0].position.value.y(), 0.0, 1e-9);
  EXPECT_NEAR(m.actions[1].position.value.x(), 0.64, 1e-9);
  EXPECT_EQ(m.actions[2].hand.value, ActionHand::kLeft);
  EXPECT_EQ(m.actions[0].priority(api::AttributeKind::kHand), 2);
  EXPECT_FALSE(m.actions[0].object_model.value);
  EXPECT_TRUE(m.objects.empty());

  // APs: before each grasp (and the pour, which closes the hand first), at
  // the start of the release, and at every action's end; in time order.
  std::map<std::pair<int, AttentionKind>, api::AttentionPoint> aps;
  for (const auto& ap : m.attention_points) aps[{ap.action_index, ap.kind}] = ap;
  EXPECT_EQ(m.attention_points.size(), 6U);
  const auto& before = aps.at({0, AttentionKind::kBeforeGrasp});
  EXPECT_NEAR(before.stamp_s, 2.0 - options.grasp_lead_s, 1e-9);
  EXPECT_NEAR(before.position.x(), 0.25, 1e-9);  // where the object is, not where the hand is then
  EXPECT_EQ(before.hand, Hand::kRight);
  EXPECT_TRUE(aps.count({1, AttentionKind::kSegmentStart}));
  EXPECT_NEAR(aps.at({1, AttentionKind::kSegmentStart}).position.x(), 0.6, 1e-9);
  EXPECT_TRUE(aps.count({2, AttentionKind::kBeforeGrasp}));
  EXPECT_EQ(aps.at({2, AttentionKind::kBeforeGrasp}).hand, Hand::kLeft);
  for (std::size_t i = 1; i < m.attention_points.size(); ++i) {
    EXPECT_LE(m.attention_points[i - 1].stamp_s, m.attention_points[i].stamp_s);
  }
}

TEST(RoughModelTest, TwoHandHandOver) {
  const std::array<std::vector<api::GloveSample>, 2> samples = {
      stream(10, [](double) { return Eigen::Vector3d(-0.2, 0.4, 0.1); }),
      stream(10, [](double) { return Eigen::Vector3d(0.2, 0.4, 0.1); })};
  const std::vector<SpottedGesture> gestures = {
      {Hand::kRight, Gesture::kHandOver, 1.0, 2.5, 0},
      {Hand::kLeft, Gesture::kPrecisionGrasp, 2.0, 2.7, 0},
      {Hand::kRight, Gesture::kRelease, 3.0, 3.4, 0},
      {Hand::kLeft, Gesture::kRelease, 6.0, 6.4, 0},
  };
  const auto m = build_rough_model(gestures, samples, "hand-over", provenance("demo-2"));
  ASSERT_EQ(m.actions.size(), 4U);
  EXPECT_EQ(m.actions[0].hand.value, ActionHand::kBoth);
  EXPECT_EQ(acting_hands(m)[0], Hand::kRight);  // the giver

  // The analysis sees one object where the giver takes it; the taker gets
  // it from the giver, and both releases act on it.
  struct OneObject : DetailedAnalysis {
    int calls = 0;
    std::optional<api::ObjectModel> analyse(const api::AttentionPoint&) override {
      ++calls;
      api::ObjectModel o;
      o.label = "cup";
      return o;
    }
  } analysis;
  auto attached = m;
  const auto report = attach_object_models(attached, analysis);
  EXPECT_EQ(analysis.calls, 1);
  EXPECT_EQ(report.recognised, 1);
  ASSERT_EQ(attached.objects.size(), 1U);
  for (const auto& a : attached.actions) EXPECT_EQ(a.object_model.value, attached.objects[0].id);
  abstract_task(attached);
  ASSERT_FALSE(attached.steps.empty());
  EXPECT_EQ(describe(attached.steps[0], attached), "Hand over cup");
}

TEST(RoughModelTest, BadInput) {
  const std::array<std::vector<api::GloveSample>, 2> samples = {
      std::vector<api::GloveSample>{}, stream(5, [](double) { return Eigen::Vector3d::Zero(); })};
  try {
    (void)build_rough_model({{Hand::kLeft, Gesture::kPowerGrasp, 1, 2, 0}}, samples, "x",
                            provenance("d"));
    FAIL();
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "samples");
  }
  api::TaskModel m;
  EXPECT_THROW((void)attach_object_model(m, 0, api::ObjectModel{}), api::InputError);
}

// A hand-made model of Table I: plate to the centre, then cup behind it,
// rice right of it, orange left of it, soda behind it; each grasp followed
// by its release, positions of the hand at release in the table frame.
api::TaskModel table_one() {
  api::TaskModel m;
  m.id = "table-one";
  m.provenance = provenance("table-one-demo");
  struct Move {
    std::string label;
    ActionSymbol grasp;
    api::RobotGrasp robot;
    Eigen::Vector3d from, to;
  };
  const std::vector<Move> moves = {
      {"plate",
       ActionSymbol::kPowerGrasp,
       api::RobotGrasp::kWrap,
       {-0.3, -0.3, 0.06},
       {0.01, -0.01, 0.06}},
      {"cup",
       ActionSymbol::kPrecisionGrasp,
       api::RobotGrasp::kPrecision,
       {0.3, -0.3, 0.06},
       {0.03, 0.22, 0.06}},
      {"rice",
       ActionSymbol::kPowerGrasp,
       api::RobotGrasp::kWrap,
       {0.1, -0.3, 0.06},
       {0.25, 0.02, 0.06}},
      {"orange",
       ActionSymbol::kPowerGrasp,
       api::RobotGrasp::kSphere,
       {-0.1, -0.3, 0.06},
       {-0.24, -0.04, 0.06}},
      {"soda",
       ActionSymbol::kPowerGrasp,
       api::RobotGrasp::kWrap,
       {0.4, -0.3, 0.06},
       {-0.04, 0.3, 0.06}},
  };
  double t = 1;
  for (const auto& mv : moves) {
    api::ObjectModel o;
    o.label = mv.label;
    api::HandAction g;
    g.time_stamp.value = {t, t + 0.5};
    g.action_symbol.value = mv.grasp;
    g.position.value = mv.from;
    g.robot_grasp = mv.robot;
    api::HandAction r;
    r.time_stamp.value = {t + 2, t + 2.4};
    r.action_symbol.value = ActionSymbol::kRelease;
    r.position.value = mv.to;
    m.actions.push_back(g);
    m.actions.push_back(r);
    const int gi = static_cast<int>(m.actions.size()) - 2;
    const std::string id = attach_object_model(m, gi, o);
    m.actions.back().object_model.value = id;
    t += 4;
  }
  return m;
}

TEST(AbstractionTest, TableOne) {
  auto m = table_one();
  abstract_task(m);
  api::validate(m);
  // Ekvall & Kragic, Table I (with the paper's "center" spelt as in pbd).
  const std::vector<std::string> expected = {
      "1. Move plate with wrap grasp to the centre",
      "2. Move cup with precision grasp, behind plate",
      "3. Move rice with wrap grasp, to the right of plate",
      "4. Move orange with sphere grasp, to the left of plate",
      "5. Move soda with wrap grasp, behind plate",
  };
  EXPECT_EQ(describe(m), expected);
  ASSERT_TRUE(m.reference_object);
  EXPECT_EQ(m.find_object(*m.reference_object)->label, "plate");
  EXPECT_NEAR(m.steps[1].relation.offset_m.y(), 0.23, 1e-9);
  EXPECT_NEAR(m.steps[1].relation.distance_m, std::hypot(0.02, 0.23), 1e-9);
  // Without robot grasps the glove's grasp names are used.
  for (auto& a : m.actions) a.robot_grasp.reset();
  abstract_task(m);
  EXPECT_EQ(describe(m.steps[1], m), "Move cup with precision grasp, behind plate");
  EXPECT_EQ(describe(m.steps[2], m), "Move rice with power grasp, to the right of plate");
}

// A pour the wrist did not turn for is the power grasp of a held transport
// (the spotter's roll also fits that); the check can be turned off.
TEST(RoughModelTest, APourWithoutAWristTurnIsAPowerGrasp) {
  EXPECT_NEAR(forearm_turn(stream(
                               8, [](double) { return Eigen::Vector3d::Zero(); }, pouring),
                           3.0, 4.5),
              1.2, 0.03);  // one 30 Hz step
  EXPECT_NEAR(forearm_turn(stream(
                               8, [](double) { return Eigen::Vector3d::Zero(); }, pouring),
                           0.0, 2.9),
              0.0, 1e-12);
  const auto still = [](double) { return Eigen::Vector3d(0.2, 0.4, 0.1); };
  const std::vector<SpottedGesture> pour = {{Hand::kRight, Gesture::kPour, 3.0, 4.5, 0}};
  const auto symbol = [&](const std::vector<api::GloveSample>& right, double min_turn) {
    RoughModelOptions o;
    o.min_pour_turn_rad = min_turn;
    const std::array<std::vector<api::GloveSample>, 2> samples = {stream(8, still), right};
    return build_rough_model(pour, samples, "p", provenance("d"), o)
        .actions.at(0)
        .action_symbol.value;
  };
  EXPECT_EQ(symbol(stream(8, still, pouring), 0.5), ActionSymbol::kPour);
  EXPECT_EQ(symbol(stream(8, still), 0.5), ActionSymbol::kPowerGrasp);
  EXPECT_EQ(symbol(stream(8, still), 0.0), ActionSymbol::kPour);
}

TEST(AbstractionTest, ClassifyPlacement) {
  const Eigen::Vector3d ref(0, 0, 0.06), none = Eigen::Vector3d::Zero();
  EXPECT_EQ(classify_placement({0.02, 0.2, 0.06}, ref, none), RelationKind::kBehind);
  EXPECT_EQ(classify_placement({0.02, -0.2, 0.06}, ref, none), RelationKind::kInFrontOf);
  EXPECT_EQ(classify_placement({-0.2, 0.1, 0.06}, ref, none), RelationKind::kLeftOf);
  EXPECT_EQ(classify_placement({0.2, -0.1, 0.06}, ref, none), RelationKind::kRightOf);
  EXPECT_EQ(classify_placement({0.01, 0.02, 0.12}, ref, none), RelationKind::kOn);
  EXPECT_EQ(classify_placement({0.01, 0.02, 0.05}, ref, none), RelationKind::kInto);
  // A large reference widens its footprint: 0.1 m from a 0.3 m tray's centre is on it.
  EXPECT_EQ(classify_placement({0.1, 0.0, 0.12}, ref, {0.3, 0.3, 0.02}), RelationKind::kOn);
  EXPECT_EQ(classify_placement({0.1, 0.0, 0.12}, ref, none), RelationKind::kRightOf);
}

TEST(AbstractionTest, PourIntoTheHeldContainer) {
  const std::array<std::vector<api::GloveSample>, 2> samples = {
      stream(20, [](double) { return Eigen::Vector3d(-0.2, 0.4, 0.1); }),
      stream(
          20, [](double) { return Eigen::Vector3d(0.2, 0.4, 0.1); }, pouring)};
  const std::vector<SpottedGesture> gestures = {
      {Hand::kLeft, Gesture::kPowerGrasp, 1.0, 1.6, 0},
      {Hand::kRight, Gesture::kPour, 3.0, 4.5, 0},
      {Hand::kRight, Gesture::kRelease, 6.0, 6.4, 0},
      {Hand::kLeft, Gesture::kRelease, 8.0, 8.4, 0},
  };
  auto m = build_rough_model(gestures, samples, "pour", provenance("pour-demo"));
  struct ByHand : DetailedAnalysis {
    std::optional<api::ObjectModel> analyse(const api::AttentionPoint& ap) override {
      api::ObjectModel o;
      o.label = ap.hand == Hand::kLeft ? "cup" : "bottle";
      return o;
    }
  } analysis;
  attach_object_models(m, analysis);
  ASSERT_TRUE(m.actions[1].target_object);
  EXPECT_EQ(m.find_object(*m.actions[1].target_object)->label, "cup");
  abstract_task(m);
  EXPECT_EQ(describe(m), (std::vector<std::string>{"1. Move cup with power grasp to the centre",
                                                   "2. Pour bottle into cup"}));
  EXPECT_EQ(m.steps[1].relation.kind, RelationKind::kInto);
}

TEST(MergeTest, KeepsConsistentActionsAndTheirSpread) {
  auto a = table_one();
  auto b = table_one();
  auto c = table_one();
  // Positions differ a little between demonstrations.
  b.actions[3].position.value.y() += 0.02;  // cup's release
  c.actions[3].position.value.y() -= 0.02;
  // b has a spurious pour nobody else did; c missed the orange (actions 6, 7).
  api::HandAction extra = b.actions[4];
  extra.action_symbol.value = ActionSymbol::kPour;
  extra.time_stamp.value = {b.actions[4].time_stamp.value.start_s + 0.1,
                            b.actions[4].time_stamp.value.start_s + 0.2};
  b.actions.insert(b.actions.begin() + 5, extra);
  c.actions.erase(c.actions.begin() + 6, c.actions.begin() + 8);
  for (auto* m : {&a, &b, &c}) api::validate(*m);
  a.provenance.demonstration_id = "demo-a";
  b.provenance.demonstration_id = "demo-b";
  c.provenance.demonstration_id = "demo-c";

  MergeReport report;
  const auto merged = merge_demonstrations({a, b, c}, "table-one-merged", {}, &report);
  api::validate(merged);
  EXPECT_EQ(report.pivot, 0);             // a is the one closest to both others
  ASSERT_EQ(merged.actions.size(), 10U);  // the pour is dropped, the orange kept (2 of 3)
  EXPECT_EQ(report.dropped, 1);
  for (const auto& act : merged.actions) EXPECT_NE(act.action_symbol.value, ActionSymbol::kPour);
  const auto& cup_release = merged.actions[3];
  ASSERT_TRUE(cup_release.spread);
  EXPECT_EQ(cup_release.spread->support, 3);
  EXPECT_EQ(cup_release.spread->demonstrations, 3);
  EXPECT_NEAR(cup_release.position.value.y(), 0.22, 1e-9);
  EXPECT_NEAR(cup_release.spread->position_sd_m.y(), 0.02 * std::sqrt(2.0 / 3.0), 1e-9);
  EXPECT_NEAR(cup_release.spread->position_sd_m.x(), 0.0, 1e-9);
  EXPECT_EQ(merged.actions[6].spread->support, 2);  // the orange's grasp
  EXPECT_EQ(merged.merged_from.size(), 3U);
  EXPECT_EQ(merged.objects.size(), 5U);
  EXPECT_EQ(describe(merged).at(3), "4. Move orange with sphere grasp, to the left of plate");
  // Round-trips like any task model.
  EXPECT_EQ(api::to_json(api::task_model_from_json(api::to_json(merged))), api::to_json(merged));

  MergeOptions all;
  all.min_support = 3;
  EXPECT_EQ(merge_demonstrations({a, b, c}, "strict", all).actions.size(), 8U);
  EXPECT_THROW((void)merge_demonstrations({a}, "one"), api::InputError);
}

// What the camera sees at an AP, from the simulator's truth.
class SimulatedAnalysis : public DetailedAnalysis {
 public:
  explicit SimulatedAnalysis(const sim::TaskRecording& rec) : rec_(rec) {}
  std::optional<api::ObjectModel> analyse(const api::AttentionPoint& ap) override {
    return rec_.seen_at(ap.stamp_s, ap.position);
  }

 private:
  const sim::TaskRecording& rec_;
};

// The chain from the glove streams' gestures on: for held-out subjects'
// simulated demonstrations of both tasks, with the gestures as they were
// performed (spotting itself is measured by pbd-eval gestures; pbd-eval
// tasks runs this chain on spotted gestures).
TEST(TaskChainTest, RecoversActionsAndRelationsOfHeldOutSubjects) {
  const auto subjects = sim::make_glove_subjects(10, 71);
  sim::GloveSimulator simulator(72);
  std::mt19937_64 rng(73);
  RoughModelOptions options;
  options.world_to_table = sim::world_to_table();
  int steps = 0, correct = 0;
  for (int s = 6; s < 10; ++s) {  // subjects 6-9: never used for anything else here
    for (int task = 0; task < 2; ++task) {
      const auto script = task == 0 ? sim::table_setting_script(rng) : sim::pour_script(rng);
      const auto rec = sim::perform(simulator, subjects[static_cast<std::size_t>(s)], script);
      std::vector<SpottedGesture> gestures;
      for (const auto& g : rec.glove.gestures)
        gestures.push_back({g.hand, g.gesture, g.start_s, g.end_s, 0});
      // Every scripted gesture is in the recording, in order.
      ASSERT_EQ(gestures.size(), script.steps.size());
      auto m =
          build_rough_model(gestures, rec.glove.samples, "sim", provenance("sim-demo"), options);
      SimulatedAnalysis analysis(rec);
      attach_object_models(m, analysis);
      abstract_task(m);
      api::validate(m);
      steps += static_cast<int>(script.expected.size());
      correct += sim::steps_as_expected(m, script);
      EXPECT_EQ(m.steps.size(), script.expected.size()) << script.name;
      // Rough-model positions are the hand's: within a few cm of the script's places.
      for (std::size_t i = 0; i < script.steps.size(); ++i) {
        if (script.steps[i].gesture != Gesture::kRelease) continue;
        EXPECT_LT((m.actions[i].position.value - script.steps[i].place).head<2>().norm(), 0.05);
      }
    }
  }
  EXPECT_EQ(correct, steps);
}

}  // namespace
}  // namespace pbd::learning
