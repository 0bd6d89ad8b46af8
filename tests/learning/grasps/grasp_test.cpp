// Grasp recognition on simulated tracker data: features, clustering, the
// recogniser on held-out subjects, segmentation, bad input.

#include "pbd/learning/grasps/grasp.hpp"

#include <gtest/gtest.h>

#include <unistd.h>
#include <Eigen/LU>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pbd/api/error.hpp"
#include "pbd/sim/devices/tracker.hpp"

namespace pbd::learning {
namespace {

using api::HumanGrasp;
using api::RobotGrasp;

TEST(FingertipFeatures, AreInvariantToWhereAndHowTheHandIsHeld) {
  api::TrackerSample s;
  s.reference_position = Eigen::Vector3d(0.1, 0.5, 0.2);
  s.reference_euler = Eigen::Vector3d(0.3, -0.2, 0.5);
  const Eigen::Matrix3d m = api::tracker_rotation(s.reference_euler);
  const std::array<Eigen::Vector3d, 3> local = {Eigen::Vector3d(0.06, 0.1, -0.02),
                                                Eigen::Vector3d(0.18, 0.03, 0),
                                                Eigen::Vector3d(0.15, -0.05, 0.01)};
  for (std::size_t f = 0; f < 3; ++f) s.tips[f] = s.reference_position + m * local[f];
  const auto p = fingertip_features(s);
  for (std::size_t f = 0; f < 3; ++f) {
    EXPECT_LT((p.segment<3>(static_cast<Eigen::Index>(3 * f)) - local[f]).norm(), 1e-12);
  }
  // M is a rotation.
  EXPECT_LT((m * m.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(m.determinant(), 1.0, 1e-12);
  s.tips[1](2) = std::nan("");
  try {
    (void)fingertip_features(s);
    FAIL();
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "tips[1]");
  }
}

TEST(KMeansTest, FindsSeparatedClustersAndIsSeeded) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> g(0, 0.1);
  const std::vector<Eigen::Vector2d> centres = {{0, 0}, {5, 0}, {0, 5}};
  Eigen::MatrixXd pts(2, 300);
  for (int i = 0; i < 300; ++i)
    pts.col(i) = centres[static_cast<std::size_t>(i % 3)] + Eigen::Vector2d(g(rng), g(rng));
  const KMeans a = KMeans::fit(pts, 3, 9);
  const KMeans b = KMeans::fit(pts, 3, 9);
  EXPECT_EQ(a.centres(), b.centres());
  for (const auto& c : centres) {
    const int k = a.nearest(c);
    EXPECT_LT((a.centres().col(k) - c).norm(), 0.05);
  }
  EXPECT_THROW((void)KMeans::fit(pts.leftCols(2), 3, 1), api::InputError);
  EXPECT_THROW((void)a.nearest(Eigen::VectorXd::Zero(3)), api::InputError);
}

class GraspRecognition : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto subjects = sim::make_subjects(10, 21);
    sim::TrackerSimulator simulator(22);
    for (const auto& subject : subjects)
      hand_size().push_back(open_hand_size(simulator.calibration(subject)));
    // Training subjects 0-6, held-out 7-9; all seven human grasps.
    for (int i = 0; i < 84; ++i) {
      const auto g = static_cast<HumanGrasp>(i % api::kHumanGraspCount);
      auto d = simulator.demonstrate(subjects[static_cast<std::size_t>(i % 7)], g);
      train_demos().push_back(d);
    }
    for (int i = 0; i < 70; ++i) {
      const auto g = static_cast<HumanGrasp>(i % api::kHumanGraspCount);
      held_out().push_back(simulator.demonstrate(subjects[static_cast<std::size_t>(7 + i % 3)], g));
    }
    recognizer() = std::make_unique<GraspRecognizer>(GraspRecognizer::train(examples()));
  }
  static std::vector<GraspExample> examples() {
    std::vector<GraspExample> out;
    for (const auto& d : train_demos()) {
      out.push_back({sim::until_object_moves(d, d.grasp_start_s - 0.2), d.human, d.robot, size(d)});
    }
    return out;
  }
  static std::vector<double>& hand_size() {
    static std::vector<double> v;
    return v;
  }
  static double size(const sim::GraspDemonstration& d) {
    return hand_size()[static_cast<std::size_t>(d.subject)];
  }
  static std::vector<sim::GraspDemonstration>& train_demos() {
    static std::vector<sim::GraspDemonstration> v;
    return v;
  }
  static std::vector<sim::GraspDemonstration>& held_out() {
    static std::vector<sim::GraspDemonstration> v;
    return v;
  }
  static std::unique_ptr<GraspRecognizer>& recognizer() {
    static std::unique_ptr<GraspRecognizer> r;
    return r;
  }
};

TEST_F(GraspRecognition, LearnsTheHumanToRobotMappingFromLabels) {
  for (int g = 0; g < api::kHumanGraspCount; ++g) {
    const auto h = static_cast<HumanGrasp>(g);
    ASSERT_TRUE(recognizer()->robot_for(h).has_value());
    EXPECT_EQ(*recognizer()->robot_for(h), sim::robot_grasp_for(h)) << api::to_string(h);
  }
}

TEST_F(GraspRecognition, RecognisesHeldOutSubjectsFarAboveChance) {
  int right = 0, total = 0;
  for (const auto& d : held_out()) {
    const auto r = recognizer()->segment_and_classify(sim::until_object_moves(d, 0.0), size(d));
    ASSERT_TRUE(r.has_value()) << r.error();
    right += r.value().robot == d.robot ? 1 : 0;
    ++total;
    EXPECT_GE(r.value().window, 5);
    EXPECT_LE(r.value().window, 20);
  }
  // Chance is 1/3; the figure of merit is pbd-eval's, this guards regressions.
  EXPECT_GT(static_cast<double>(right) / total, 0.9) << right << " of " << total;
}

TEST_F(GraspRecognition, HandSizeComesFromTheCalibrationAndIsRequired) {
  // The open-hand size is the subject's hand scale times the model hand's
  // size, within what the fingertip sensor offsets (a few mm) move it.
  const auto subjects = sim::make_subjects(10, 21);
  double nominal = 0;
  for (std::size_t i = 0; i < subjects.size(); ++i)
    nominal += hand_size()[i] / subjects[i].hand_scale / subjects.size();
  EXPECT_GT(nominal, 0.08);  // m: fingertips some 10-18 cm from the back of the hand
  EXPECT_LT(nominal, 0.2);
  for (std::size_t i = 0; i < subjects.size(); ++i) {
    EXPECT_NEAR(hand_size()[i] / (subjects[i].hand_scale * nominal), 1.0, 0.06) << "subject " << i;
  }
  EXPECT_THROW((void)open_hand_size({}), api::InputError);
  // Without the size the recogniser cannot normalise: a typed error, named.
  auto bad = examples();
  bad[2].hand_size_m = 0;
  try {
    (void)GraspRecognizer::train(bad, {.clusters = 5});
    FAIL();
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "examples[2].hand_size_m");
  }
  EXPECT_THROW((void)recognizer()->postures(held_out().front().samples, -1.0), api::InputError);
  // In metres (the paper's features) no size is needed.
  EXPECT_NO_THROW((void)GraspRecognizer::train(bad, {.clusters = 5, .normalise_hand_size = false}));
}

TEST_F(GraspRecognition, PerHumanGraspModelsNameTheHumanGraspToo) {
  const auto per_human = GraspRecognizer::train(examples(), {.model_per_robot_grasp = false});
  int robot_right = 0, human_right = 0;
  for (const auto& d : held_out()) {
    const auto r = per_human.segment_and_classify(sim::until_object_moves(d, 0.0), size(d));
    ASSERT_TRUE(r.has_value()) << r.error();
    ASSERT_TRUE(r.value().human.has_value());
    robot_right += r.value().robot == d.robot ? 1 : 0;
    human_right += *r.value().human == d.human ? 1 : 0;
  }
  // Chance is 1/3 and 1/7.
  EXPECT_GT(robot_right, static_cast<int>(held_out().size()) * 3 / 4);
  EXPECT_GT(human_right, static_cast<int>(held_out().size()) / 2);
  // The default, one model per robot grasp, does not name the human grasp.
  const auto r = recognizer()->segment_and_classify(
      sim::until_object_moves(held_out().front(), 0.0), size(held_out().front()));
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r.value().human.has_value());
}

TEST_F(GraspRecognition, TooFewPostureChangesIsAResultNotAThrow) {
  const auto& d = held_out().front();
  const std::vector<api::TrackerSample> one(d.samples.begin(), d.samples.begin() + 1);
  const auto r = recognizer()->segment_and_classify(one, size(d));
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().find("posture changes"), std::string::npos);
}

// A saved recogniser loads to one that decides every held-out grasp as the
// original does, for both model kinds.
TEST_F(GraspRecognition, SavedAndLoadedRecognisesTheSame) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("pbd-grasp-io-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto per_human = GraspRecognizer::train(examples(), {.model_per_robot_grasp = false});
  for (const GraspRecognizer* r :
       {static_cast<const GraspRecognizer*>(recognizer().get()), &per_human}) {
    const auto path = dir / "grasp.json";
    r->save(path, "test");
    const auto loaded = GraspRecognizer::load(path);
    EXPECT_EQ(loaded.options().model_per_robot_grasp, r->options().model_per_robot_grasp);
    EXPECT_EQ(loaded.options().clusters, r->options().clusters);
    for (int g = 0; g < api::kHumanGraspCount; ++g) {
      EXPECT_EQ(loaded.robot_for(static_cast<HumanGrasp>(g)),
                r->robot_for(static_cast<HumanGrasp>(g)));
    }
    for (const auto& d : held_out()) {
      const auto history = sim::until_object_moves(d, 0.0);
      const auto a = r->segment_and_classify(history, size(d));
      const auto b = loaded.segment_and_classify(history, size(d));
      ASSERT_EQ(a.has_value(), b.has_value());
      if (!a) continue;
      EXPECT_EQ(a.value().robot, b.value().robot);
      EXPECT_EQ(a.value().human, b.value().human);
      EXPECT_EQ(a.value().window, b.value().window);
      EXPECT_NEAR(a.value().log_likelihood, b.value().log_likelihood,
                  1e-6 * std::abs(a.value().log_likelihood));
    }
  }
  std::filesystem::remove_all(dir);
}

// A damaged or foreign file is refused with the member and the file named.
TEST_F(GraspRecognition, LoadErrorsNameTheFileAndTheField) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("pbd-grasp-bad-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto good = dir / "good.json";
  recognizer()->save(good);
  const nlohmann::json original = nlohmann::json::parse(std::ifstream(good));
  const auto expect_refused = [&](const std::function<void(nlohmann::json&)>& damage,
                                  const std::string& field) {
    nlohmann::json j = original;
    damage(j);
    const auto path = dir / "bad.json";
    std::ofstream(path) << j.dump();
    try {
      (void)GraspRecognizer::load(path);
      ADD_FAILURE() << "accepted a file with a bad " << field;
    } catch (const ModelFormatError& e) {
      EXPECT_EQ(e.field(), field) << e.what();
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    }
  };
  expect_refused([](auto& j) { j["grasp"]["version"] = 99; }, "grasp.version");
  expect_refused([](auto& j) { j.erase("grasp"); }, "file.grasp");
  expect_refused([](auto& j) { j["grasp"]["centres"][3].erase(0); }, "grasp.centres[3]");
  expect_refused([](auto& j) { j["grasp"]["centres"].erase(0); }, "grasp.centres");
  expect_refused([](auto& j) { j["grasp"]["options"]["clusters"] = "fifty"; },
                 "grasp.options.clusters");
  expect_refused(
      [](auto& j) {
        j["grasp"]["label_counts"]["claw"] = {{"wrap", 1}};
      },
      "grasp.label_counts.claw");
  expect_refused([](auto& j) { j["models"][1]["name"] = "wrap"; }, "models[1].name");
  expect_refused([](auto& j) { j["models"][0]["name"] = "pinch"; }, "models[0].name");
  expect_refused([](auto& j) { j["models"][2]["emission"]["prob"][0].erase(0); },
                 "models[2].emission.prob[1]");
  expect_refused([](auto& j) { j["version"] = 7; }, "version");
  EXPECT_THROW((void)GraspRecognizer::load(dir / "missing.json"), ModelFormatError);
  std::filesystem::remove_all(dir);
}

// The committed recogniser pbd-learning loads: the paper's structure.
TEST(GraspRecognizerFile, TheCommittedFileIsThePapersRecogniser) {
  const auto r = GraspRecognizer::load(std::string(PBD_DATA_DIR) + "/models/grasp.json");
  EXPECT_EQ(r.options().clusters, 50);
  EXPECT_EQ(r.options().states, 5);
  EXPECT_EQ(r.options().min_seq, 5);
  EXPECT_EQ(r.options().max_seq, 20);
  EXPECT_TRUE(r.options().model_per_robot_grasp);
  for (int g = 0; g < api::kHumanGraspCount; ++g) {
    const auto h = static_cast<HumanGrasp>(g);
    EXPECT_EQ(r.robot_for(h), sim::robot_grasp_for(h)) << api::to_string(h);
  }
}

TEST(GraspRecognizerTraining, BadSamplesAreNamed) {
  const auto subjects = sim::make_subjects(1, 3);
  sim::TrackerSimulator simulator(4);
  auto d = simulator.demonstrate(subjects[0], HumanGrasp::kTripod);
  d.samples[3].reference_euler(0) = std::numeric_limits<double>::infinity();
  try {
    (void)GraspRecognizer::train({{d.samples, d.human, d.robot, 0.12}}, {.clusters = 5});
    FAIL();
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "examples[0].samples[3].reference_euler");
  }
  EXPECT_THROW((void)GraspRecognizer::train({}), api::InputError);
}

}  // namespace
}  // namespace pbd::learning
