// The attention-point analysis and the scene tracker on held-out rendered
// scenes (the object library is trained on seeds 5000-5039,
// object_library.hpp). Figures are printed; the assertions are the goals.

#include "pbd/perception/attention/attention.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>

#include <nlohmann/json.hpp>

#include "object_library.hpp"
#include "pbd/bundle/bundle.hpp"
#include "pbd/perception/objects/pictures.hpp"
#include "pbd/perception/scene/cloud.hpp"
#include "pbd/perception/stereo/calibration.hpp"
#include "pbd/perception/tracking/scene_tracker.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::perception {
namespace {

struct Fixture {
  api::StereoRig rig = sim::head_stereo_rig(280, 200);
  api::ObjectCatalog cat = api::load_object_catalog(api::default_object_catalog_path());
  sim::StereoRenderer renderer{rig, cat};
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

const ObjectLibrary& full_library() {
  static const ObjectLibrary lib = [] {
    const auto t0 = std::chrono::steady_clock::now();
    auto l = perception_service::render_object_library(fixture().rig, fixture().cat);
    std::printf("object library: %d training views, %zu labels, trained in %.2f s\n", l.views,
                l.recogniser.models().size(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return l;
  }();
  return lib;
}

// A held-out scene and an attention point as pbd-learning sets it before a
// grasp of a visible object: where the hand will close on object `target` (beside it on the
// demonstrator's side, +y, at half its height); the frame is taken a moment
// before, with the hand on its way there (10 cm behind and 8 cm above).
struct ApScene {
  sim::Scene scene;
  std::size_t target = 0;
  Eigen::Vector3d ap;
};

ApScene ap_scene(std::uint64_t seed, bool with_hand = true) {
  auto& f = fixture();
  sim::SceneSamplerOptions so;
  so.occluder_probability = 0;
  ApScene s;
  s.scene = sim::sample_scene(f.cat, seed, so);
  // The target: the first object from seed % n on that the camera sees
  // (at least 300 pixels without the hand; a hidden one cannot be labelled).
  const auto plain = f.renderer.render(s.scene, seed);
  const std::size_t n = s.scene.objects.size();
  s.target = static_cast<std::size_t>(seed % n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t c = (static_cast<std::size_t>(seed) + k) % n;
    const auto id = static_cast<std::uint16_t>(sim::kFirstObjectId + c);
    if (std::count(plain.ids.data.begin(), plain.ids.data.end(), id) >= 300) {
      s.target = c;
      break;
    }
  }
  const auto& o = s.scene.objects[s.target];
  const auto& t = f.cat.objects[o.model];
  const Eigen::Vector3d pos = o.pose.translation();
  s.ap = pos + Eigen::Vector3d(0, std::min(t.footprint_radius(), 0.05) + 0.02,
                               0.5 * t.bounds().max().z());
  if (with_hand) {
    sim::Occluder hand;
    hand.hand = s.ap + Eigen::Vector3d(0, 0.10, 0.08);
    hand.elbow = hand.hand + Eigen::Vector3d(0.05, 0.3, 0.15);
    s.scene.occluder = hand;
  }
  return s;
}

// The analysis's choices (region choice, shape check, mask erosion,
// template-matching settings) were made looking at seeds 9000-9039 and
// 12000-12039; the figure is measured on seeds 15000-15099, which nothing
// was tuned on.
TEST(AttentionAnalysis, LabelsTheObjectAtTheAttentionPointOnHeldOutScenes) {
  auto& f = fixture();
  constexpr std::uint64_t kFirst = 15000;
  AttentionAnalyser analyser(f.rig, f.cat, full_library());
  constexpr int kScenes = 100;
  int correct = 0, wrong = 0, unknown = 0, failed = 0;
  std::vector<double> err_mm;
  double seconds = 0;
  for (int i = 0; i < kScenes; ++i) {
    const auto s = ap_scene(kFirst + static_cast<std::uint64_t>(i));
    const auto frame = f.renderer.render(s.scene, kFirst + static_cast<std::uint64_t>(i));
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = analyser.analyse(frame.left, frame.right, s.ap);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto& truth = f.cat.objects[s.scene.objects[s.target].model].name;
    if (!r) {
      ++failed;
      std::printf("  scene %d (%s): %s\n", i, truth.c_str(), r.error().message.c_str());
      continue;
    }
    const auto& res = r.value();
    if (std::getenv("PBD_ATTENTION_DEBUG")) {
      const auto& h = res.model.shape_histogram;
      const auto tk = s.scene.objects[s.target].model;
      std::printf(
          "  dbg %d %s -> %s (colour first %s d/max %.2f, second %.2f) shape best %s, truth/best "
          "%.2f\n",
          i, truth.c_str(), res.model.label.c_str(), res.recognition.ranked[0].label.c_str(),
          res.recognition.ranked[0].distance / analyser.library().recogniser.options().max_distance,
          res.recognition.ranked[1].distance / analyser.library().recogniser.options().max_distance,
          f.cat.objects[res.best_shape].name.c_str(), h[tk] / h[res.best_shape]);
    }
    EXPECT_EQ(res.model.shape_histogram.size(), f.cat.objects.size());
    if (res.model.label == truth) {
      ++correct;
      err_mm.push_back(
          1000 * (res.position - s.scene.objects[s.target].pose.translation()).head<2>().norm());
    } else if (res.model.label == kUnknownLabel) {
      ++unknown;
    } else {
      ++wrong;
      std::printf("  scene %d: %s labelled %s\n", i, truth.c_str(), res.model.label.c_str());
    }
  }
  std::sort(err_mm.begin(), err_mm.end());
  const double median = err_mm.empty() ? 0 : err_mm[err_mm.size() / 2],
               worst = err_mm.empty() ? 0 : err_mm.back();
  const double p90 =
      err_mm.empty() ? 0 : err_mm[std::min(err_mm.size() - 1, err_mm.size() * 9 / 10)];
  std::printf(
      "AP analysis on %d held-out scenes (seeds %d-%d, the hand approaching): correct %d (%.0f "
      "%%), wrong %d, unknown %d, "
      "no object %d; position error of the correct ones median %.1f mm, p90 %.1f mm, max %.1f mm; "
      "%.0f ms per AP\n",
      kScenes, static_cast<int>(kFirst), static_cast<int>(kFirst) + kScenes - 1, correct,
      100.0 * correct / kScenes, wrong, unknown, failed, median, p90, worst,
      1000 * seconds / kScenes);
  EXPECT_GE(correct, kScenes * 8 / 10);
  EXPECT_LE(wrong, kScenes / 20);
  EXPECT_LT(median, 15.0);
}

TEST(AttentionAnalysis, SaysUnknownForAnObjectNotInTheLibrary) {
  auto& f = fixture();
  int unknown = 0, labelled = 0, no_object = 0;
  for (const std::string left_out : {"cup", "dish", "bottle"}) {
    AttentionAnalyser analyser(
        f.rig, f.cat, perception_service::render_object_library(f.rig, f.cat, {}, {left_out}));
    int n = 0;
    for (std::uint64_t seed = 9100; seed < 9400 && n < 6; ++seed) {
      auto s = ap_scene(seed);
      if (f.cat.objects[s.scene.objects[s.target].model].name != left_out) continue;
      ++n;
      const auto frame = f.renderer.render(s.scene, seed);
      const auto r = analyser.analyse(frame.left, frame.right, s.ap);
      if (!r) {
        ++no_object;
        std::printf("  %s seed %llu: %s\n", left_out.c_str(), static_cast<unsigned long long>(seed),
                    r.error().message.c_str());
        ASSERT_EQ(r.error().kind, AttentionFailure::kNoObject);
        continue;
      }
      if (r.value().model.label == kUnknownLabel)
        ++unknown;
      else
        ++labelled, std::printf("  %s (not stored) labelled %s\n", left_out.c_str(),
                                r.value().model.label.c_str());
    }
    EXPECT_EQ(n, 6) << left_out;
  }
  std::printf(
      "objects not in the library (cup, dish, bottle left out in turn; 18 APs): %d answered "
      "\"unknown\", %d a (wrong) label, "
      "%d no object found\n",
      unknown, labelled, no_object);
  EXPECT_GE(unknown, 14);
  EXPECT_LE(labelled, 2);
}

TEST(AttentionAnalysis, WritesPicturesAndReportsBadFramesAndEmptyPlaces) {
  auto& f = fixture();
  AttentionAnalyser analyser(f.rig, f.cat, full_library());
  const auto s = ap_scene(9001);
  const auto frame = f.renderer.render(s.scene, 9001);
  const auto r = analyser.analyse(frame.left, frame.right, s.ap);
  ASSERT_TRUE(r) << r.error().message;
  const auto dir = std::filesystem::temp_directory_path() / "pbd-attention-test";
  std::filesystem::remove_all(dir);
  const auto pics = analyser.write_pictures(r.value(), frame.left, dir.string());
  EXPECT_GE(pics.files.size(), 5U);
  for (const auto& p : pics.files) EXPECT_GT(std::filesystem::file_size(dir / p), 100U) << p;
  // The mask covers the target's pixels more than any other label's.
  const auto& mask = r.value().region.mask;
  std::size_t on_target = 0, on_mask = 0;
  for (std::size_t p = 0; p < mask.data.size(); ++p) {
    if (mask.data[p] == 0) continue;
    ++on_mask;
    on_target += frame.ids.data[p] == sim::kFirstObjectId + s.target ? 1 : 0;
  }
  EXPECT_GT(on_target, on_mask * 8 / 10);

  // A frame of another size: a bad frame, not an exception.
  const api::ImageRgb8 small(100, 80, 3, 128);
  const auto bad = analyser.analyse(small, small, s.ap);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().kind, AttentionFailure::kBadFrame);
  EXPECT_EQ(bad.error().code, ErrorCode::kImageSize);
  // An attention point over bare table far from every object.
  const auto none = analyser.analyse(frame.left, frame.right, Eigen::Vector3d(0.55, -0.35, 0.1));
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().kind, AttentionFailure::kNoObject);
}

// The bundled table-setting demonstration (data/bundles/table-setting, the
// e2e test's, seen by the wide camera): at each grasp of the truth, the
// attention point pbd-learning sets (the hand's position where it closes,
// learning.grasp_lead_s = 1.5 s before the grasp starts) analysed on the
// frame just before it and the two older ones, the answer kept as
// pbd-perception keeps it (a recognised label nearest its stored model).
// Every object must come out as itself. The rice packet stands at the
// image's right border, cut short by it: its template is started flush with
// the region's sides, and its points beyond the border do not count
// against it (shape_matches()); started at the region's middle alone it
// fitted worse than the bottle's and the pack's, and the shape check made
// it "unknown".
TEST(AttentionAnalysis, LabelsTheTableSettingBundlesObjects) {
  const bundle::BundleReader bundle(std::filesystem::path(PBD_DATA_DIR) / "bundles/table-setting");
  const auto truth = nlohmann::json::parse(bundle.manifest().json).at("truth");
  const auto& rig = bundle.manifest().calibration;
  auto& f = fixture();
  AttentionAnalyser analyser(rig, f.cat, perception_service::render_object_library(rig, f.cat));
  constexpr double kLeadS = 1.5;
  std::vector<std::string> objects;
  for (const auto& e : truth.at("expected")) objects.push_back(e.at("object"));
  std::size_t step = 0;
  int right = 0;
  api::ImageRgb8 left, right_image;
  for (const auto& g : truth.at("gestures")) {
    if (g.at("gesture") == "release" || step >= objects.size()) continue;
    const auto& stream = bundle.streams().glove[g.at("hand") == "left" ? 0 : 1];
    const double close_s = std::max(g.at("start_s").get<double>(), g.at("end_s").get<double>());
    const auto at =
        std::lower_bound(stream.begin(), stream.end(), close_s,
                         [](const api::GloveSample& s, double t) { return s.stamp_s < t; });
    ASSERT_NE(at, stream.end());
    const Eigen::Vector3d ap = bundle.manifest().world_to_table * at->position;
    const double ap_s = g.at("start_s").get<double>() - kLeadS;
    std::size_t newest = 0;
    while (newest + 1 < bundle.frame_count() && bundle.frame_stamp(newest + 1) <= ap_s) ++newest;
    std::string label = "(no object)";
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < 3 && k <= newest; ++k) {
      bundle.read_frame(newest - k, left, right_image);
      const auto r = analyser.analyse(left, right_image, ap);
      if (!r) continue;
      const auto& res = r.value();
      const double score =
          (res.model.label != kUnknownLabel ? 0.0 : 1e6) + res.recognition.ranked[0].distance;
      std::printf(
          "  %s, frame %zu: %s (nearest %s %.3g, %s %.3g; limit %.3g; best template %s; shape "
          "histogram, mm:",
          objects[step].c_str(), newest - k, res.model.label.c_str(),
          res.recognition.ranked[0].label.c_str(), res.recognition.ranked[0].distance,
          res.recognition.ranked[1].label.c_str(), res.recognition.ranked[1].distance,
          analyser.library().recogniser.options().max_distance,
          f.cat.objects[res.best_shape].name.c_str());
      for (double h : res.model.shape_histogram) std::printf(" %.1f", 1000 * h);
      std::printf(")\n");
      if (score < best) best = score, label = res.model.label;
    }
    std::printf("table setting, grasp %zu (%s): %s\n", step, objects[step].c_str(), label.c_str());
    EXPECT_TRUE(label == objects[step] || label == kUnknownLabel)
        << objects[step] << " labelled " << label;
    right += label == objects[step] ? 1 : 0;
    ++step;
  }
  EXPECT_EQ(step, objects.size());
  EXPECT_EQ(right, static_cast<int>(objects.size()));
  std::printf("table setting: %d of %zu objects recognised\n", right, objects.size());
}

TEST(SceneTracker, ObjectsMatchTheTruthAndAMovedObjectIsCleared) {
  auto& f = fixture();
  constexpr double kTolM = 0.02;  // horizontal position tolerance
  int matched = 0, truths = 0, extra = 0, labelled_right = 0;
  for (std::uint64_t seed = 9500; seed < 9510; ++seed) {
    SceneTracker tracker(f.rig, f.cat, full_library());
    sim::SceneSamplerOptions so;
    so.occluder_probability = 0;
    const auto scene = sim::sample_scene(f.cat, seed, so);
    api::SceneDescription got;
    for (int k = 0; k < 2; ++k) {
      const auto frame = f.renderer.render(scene, seed * 10 + static_cast<std::uint64_t>(k));
      auto r = tracker.update(frame.left, frame.right, 0.5 * k);
      ASSERT_TRUE(r) << r.error().message;
      got = r.value();
    }
    EXPECT_EQ(got.revision, 2U);
    EXPECT_DOUBLE_EQ(got.stamp_s, 0.5);
    std::vector<bool> used(got.objects.size(), false);
    for (const auto& o : scene.objects) {
      ++truths;
      for (std::size_t j = 0; j < got.objects.size(); ++j) {
        if (used[j] || (got.objects[j].position - o.pose.translation()).head<2>().norm() > kTolM)
          continue;
        used[j] = true;
        ++matched;
        labelled_right += got.objects[j].label == f.cat.objects[o.model].name ? 1 : 0;
        break;
      }
    }
    extra += static_cast<int>(std::count(used.begin(), used.end(), false));
  }
  std::printf(
      "scene tracker on 10 held-out scenes: %d of %d objects found within %.0f mm (%d with the "
      "right label), %d extra\n",
      matched, truths, 1000 * kTolM, labelled_right, extra);
  EXPECT_GE(matched, truths * 8 / 10);
  EXPECT_GE(labelled_right, matched * 8 / 10);
  EXPECT_LE(extra, truths / 10);

  // Move one object away: its old place is free in the map after the next update.
  SceneTracker tracker(f.rig, f.cat, full_library());
  sim::Scene scene;
  sim::PlacedObject box;
  box.model = f.cat.index_of("pack");
  box.pose.translation() = Eigen::Vector3d(-0.1, 0.1, 0);
  scene.objects.push_back(box);
  for (int k = 0; k < 3; ++k)
    ASSERT_TRUE(tracker.update(f.renderer.render(scene, 1 + static_cast<std::uint64_t>(k)).left,
                               f.renderer.render(scene, 1 + static_cast<std::uint64_t>(k)).right,
                               k));
  const Eigen::Vector3d old_top(-0.1, 0.1, f.cat.objects[box.model].bounds().max().z() - 0.005);
  const Eigen::AlignedBox3d old_box(old_top - Eigen::Vector3d(0.02, 0.02, 0.02),
                                    old_top + Eigen::Vector3d(0.02, 0.02, 0.01));
  EXPECT_TRUE(tracker.map().any_occupied(old_box));
  ASSERT_EQ(tracker.scene().objects.size(), 1U);
  scene.objects[0].pose.translation() = Eigen::Vector3d(0.15, 0.05, 0);
  const auto moved = f.renderer.render(scene, 7);
  const auto r = tracker.update(moved.left, moved.right, 3);
  ASSERT_TRUE(r);
  EXPECT_FALSE(tracker.map().any_occupied(old_box)) << "the pack's old place is cleared";
  ASSERT_EQ(r.value().objects.size(), 1U);
  EXPECT_LT((r.value().objects[0].position - scene.objects[0].pose.translation()).head<2>().norm(),
            kTolM);
  // The octomap file the scene refers to.
  const auto bt = (std::filesystem::temp_directory_path() / "pbd-scene-tracker-test.bt").string();
  tracker.save_map(bt);
  EXPECT_EQ(tracker.scene().octomap_path, bt);
  EXPECT_EQ(TableMap::load(bt).occupied_count(), tracker.map().occupied_count());
  // A bad frame is counted, the scene stays.
  const api::ImageRgb8 small(100, 80, 3, 128);
  EXPECT_FALSE(tracker.update(small, small, 4));
  EXPECT_EQ(tracker.frames_failed(), 1U);
  EXPECT_EQ(tracker.scene().revision, 4U);
}

}  // namespace
}  // namespace pbd::perception
