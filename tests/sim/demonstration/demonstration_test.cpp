// Simulated demonstrations (sim/demonstration): rendered frames show the
// objects where the truth says, a written demonstration bundle carries its
// truth and validates, and the tracker stream follows the scripted grasps.

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "pbd/api/error.hpp"
#include "pbd/bundle/bundle.hpp"
#include "pbd/learning/grasps/grasp.hpp"
#include "pbd/sim/demonstration/demonstration.hpp"
#include "pbd/sim/devices/tracker.hpp"

namespace pbd::sim {
namespace {

using namespace pbd::bundle;
namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) /
                     ("pbd_demonstration_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  return d;
}

// The label the left camera sees at the projection of table point p.
std::uint16_t label_at(const StereoFrame& f, const api::StereoRig& rig, const Eigen::Vector3d& p) {
  const Eigen::Vector2d uv = rig.left.project(rig.table_from_left.inverse() * p);
  const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
  if (u < 0 || v < 0 || u >= f.ids.width || v >= f.ids.height) return 0xffff;
  return f.ids.at(u, v);
}

TEST(DemonstrationTest, RenderedFramesShowObjectsWhereTheTruthSays) {
  const TaskRecording rec = simulate_demonstration("pour", 77);
  DemonstrationRenderOptions o;
  o.fps = 2;
  const DemonstrationRenderer r(rec, o);
  ASSERT_GT(r.frame_count(), 10u);
  StereoFrame f;
  const auto check_at_rest = [&](std::size_t i) {
    r.render(i, f);
    const double t = r.frame_stamp(i);
    for (std::size_t k = 0; k < rec.objects.size(); ++k) {
      std::optional<Eigen::Vector3d> at;
      for (const auto& s : rec.objects[k]) {
        if (s.from_s <= t) at = s.position;
      }
      if (!at) continue;
      // The middle of the object's front face (towards the camera).
      const double h = rec.script.objects[k].dimensions.z() / 2;
      const Eigen::Vector3d mid = *at + Eigen::Vector3d(0, 0, h);
      EXPECT_EQ(label_at(f, r.rig(), mid), kFirstObjectId + k)
          << rec.script.objects[k].label << " at frame " << i << " (t " << t << ")";
    }
  };
  check_at_rest(0);
  check_at_rest(r.frame_count() - 1);
  // While the cup (object 0) is held, it moves with the left hand: its pose
  // in the scene is the hand's position less the grip offset, rotated with it.
  const auto& track = rec.objects[0];
  ASSERT_GE(track.size(), 3u);
  ASSERT_FALSE(track[1].position.has_value());
  const double lifted = track[1].from_s, put_down = track[2].from_s;
  const double mid_t = (lifted + put_down) / 2;
  const Scene s = r.scene_at(mid_t);
  const Eigen::Vector3d cup = s.objects[0].pose.translation();
  // Carried to where it is put down: just before the release it is there.
  const Eigen::Vector3d place = *track[2].position;
  ASSERT_GT((place - rec.script.objects[0].position).norm(), 0.04);
  EXPECT_LT((r.scene_at(put_down - 0.05).objects[0].pose.translation() - place).norm(), 0.03);

  // The hand sensor at mid_t (nearest sample of the left glove), table frame.
  const auto& left = rec.glove.samples[0];
  const auto near = std::min_element(left.begin(), left.end(), [&](const auto& a, const auto& b) {
    return std::abs(a.stamp_s - mid_t) < std::abs(b.stamp_s - mid_t);
  });
  const Eigen::Vector3d hand = world_to_table() * near->position;
  EXPECT_LT((cup - hand).norm(), kGripHeight + 0.05) << "the cup is in the left hand";
  // The render shows it there.
  r.render(static_cast<std::size_t>(std::floor(mid_t * o.fps)), f);
  std::size_t cup_pixels = 0;
  for (auto id : f.ids.data) cup_pixels += id == kFirstObjectId;
  EXPECT_GT(cup_pixels, 100u);
  // And the occluder (the hand and arm) is in view.
  std::size_t occ = 0;
  for (auto id : f.ids.data) occ += id == kOccluderId;
  EXPECT_GT(occ, 50u);
}

TEST(DemonstrationTest, DemonstrationBundleCarriesTruthAndValidates) {
  const TaskRecording rec = simulate_demonstration("pour", 78);
  DemonstrationRenderOptions o;
  o.fps = 1;
  o.width = 140;
  o.height = 100;
  const fs::path d = fresh_dir("demo");
  const BundleManifest mf = write_demonstration_bundle(d, rec, "pour test", "pour", o);
  EXPECT_TRUE(mf.has_truth);
  ASSERT_TRUE(mf.devices.tracker_rate_hz.has_value());
  EXPECT_EQ(*mf.devices.tracker_rate_hz, 30);
  EXPECT_GT(mf.tracker_samples[0], 0u);
  EXPECT_NE(mf.json.find("\"tracker_grasps\""), std::string::npos);
  EXPECT_EQ(mf.glove_samples[0], rec.glove.samples[0].size());
  EXPECT_EQ(mf.frames, static_cast<std::size_t>(std::floor(mf.duration_s)) + 1);
  const BundleManifest v = validate_bundle(d, true);
  EXPECT_EQ(v.json, mf.json);
  EXPECT_NE(mf.json.find("\"expected\""), std::string::npos);
  EXPECT_NE(mf.json.find("\"bottle\""), std::string::npos);
  EXPECT_THROW(simulate_demonstration("juggling", 1), api::InputError);
}

// The tracker stream of a simulated demonstration is consistent with its
// scripted grasps: a grasp recogniser trained on the tracker simulator's
// isolated demonstrations (other subjects) names the robot grasp of Table I
// for each grasp, from the stream up to the moment the object moves; and the
// reference sensor is where the glove's hand sensor is.
TEST(DemonstrationTest, TrackerStreamFollowsTheScriptedGrasps) {
  const auto subjects = make_subjects(12, 21);
  TrackerSimulator trainer(22);
  std::vector<learning::GraspExample> examples;
  for (int i = 0; i < 84; ++i) {
    const auto& subject = subjects[static_cast<std::size_t>(4 + i % 8)];
    const auto d =
        trainer.demonstrate(subject, static_cast<api::HumanGrasp>(i % api::kHumanGraspCount));
    examples.push_back({until_object_moves(d, d.grasp_start_s - 0.2), d.human, d.robot,
                        learning::open_hand_size(trainer.calibration(subject))});
  }
  const auto recognizer = learning::GraspRecognizer::train(examples);

  const TaskRecording rec = simulate_demonstration("table", 901);
  DemonstrationRenderOptions o;
  o.fps = 1;
  o.tracker_seed = 5;
  const DemonstrationRenderer r(rec, o);
  const BundleStreams s = r.streams();
  ASSERT_TRUE(s.tracker.has_value());
  const auto truth = nlohmann::json::parse(r.info("t", "table_setting").truth_json);
  ASSERT_EQ(truth.at("tracker_grasps").size(), 5u);
  TrackerSimulator calib(99);
  const double hand =
      learning::open_hand_size(calib.calibration(make_subjects(4, o.tracker_seed)[0]));
  int right = 0;
  std::vector<std::string> got;
  for (const auto& g : truth.at("tracker_grasps")) {
    const auto h = g.at("hand") == "left" ? 0u : 1u;
    const double moves = g.at("object_moves_s").get<double>();
    std::vector<api::TrackerSample> history;
    for (const auto& t : (*s.tracker)[h]) {
      if (t.stamp_s <= moves) history.push_back(t);
    }
    const auto res = recognizer.segment_and_classify(history, hand);
    ASSERT_TRUE(res.has_value()) << res.error();
    got.push_back(g.at("object").get<std::string>() + ": " +
                  std::string(api::to_string(res.value().robot)));
    right += api::to_string(res.value().robot) == g.at("robot_grasp").get<std::string>();
  }
  // Table I: plate wrap, cup precision, rice wrap, orange sphere, soda wrap.
  EXPECT_EQ(right, 5) << ::testing::PrintToString(got);
  // The back-of-hand sensor follows the glove's hand sensor (within the sensors' noise).
  for (std::size_t h = 0; h < 2; ++h) {
    const auto& glove = s.glove[h];
    for (const auto& t : (*s.tracker)[h]) {
      const auto near =
          std::min_element(glove.begin(), glove.end(), [&](const auto& a, const auto& b) {
            return std::abs(a.stamp_s - t.stamp_s) < std::abs(b.stamp_s - t.stamp_s);
          });
      if (std::abs(near->stamp_s - t.stamp_s) > 0.02) continue;  // a dropped glove sample
      ASSERT_LT((near->position - t.reference_position).norm(), 0.03)
          << "hand " << h << " at " << t.stamp_s;
    }
  }
}

}  // namespace
}  // namespace pbd::sim
