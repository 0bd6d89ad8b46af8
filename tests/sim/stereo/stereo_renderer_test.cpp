#include "pbd/sim/stereo/stereo_renderer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "pbd/api/error.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::sim {
namespace {

api::ObjectCatalog catalog() {
  return api::load_object_catalog(api::default_object_catalog_path());
}

TEST(ObjectCatalog, HoldsThePapersObjectsWithRealDimensions) {
  const auto cat = catalog();
  for (const char* name : {"pack", "dish", "bottle", "cup", "soda", "plate", "rice", "orange"}) {
    EXPECT_NE(cat.find(name), nullptr) << name;
  }
  const auto* soda = cat.find("soda");
  ASSERT_NE(soda, nullptr);
  ASSERT_EQ(soda->parts.size(), 1U);
  EXPECT_EQ(soda->parts[0].shape, api::Shape::kCylinder);
  EXPECT_NEAR(soda->parts[0].radius(), 0.033, 1e-12);
  EXPECT_NEAR(soda->bounds().max().z(), 0.122, 1e-12);
  EXPECT_NEAR(soda->bounds().min().z(), 0.0, 1e-12);  // stands on its frame's z = 0
  EXPECT_TRUE(soda->contains(Eigen::Vector3d(0, 0, 0.06)));
  EXPECT_FALSE(soda->contains(Eigen::Vector3d(0.04, 0, 0.06)));
  EXPECT_NEAR(cat.find("orange")->footprint_radius(), 0.0375, 1e-9);
}

TEST(ObjectCatalog, RejectsBadFilesNamingTheField) {
  const std::string good =
      R"({"format":"pbd.objects","version":1,"objects":[{"name":"a","colour":[1,2,3],
    "parts":[{"shape":"sphere","radius":0.1,"position":[0,0,0.1]}]}]})";
  EXPECT_NO_THROW((void)api::parse_object_catalog(good));
  const auto field_of = [](const std::string& text) {
    try {
      (void)api::parse_object_catalog(text);
    } catch (const api::InputError& e) {
      return e.field();
    }
    return std::string("(no error)");
  };
  std::string bad = good;
  bad.replace(bad.find("\"radius\":0.1"), 12, "\"radius\":-1");
  EXPECT_EQ(field_of(bad), "objects[0].parts[0].radius");
  bad = good;
  bad.replace(bad.find("sphere"), 6, "cone");
  EXPECT_EQ(field_of(bad), "objects[0].parts[0].shape");
  EXPECT_EQ(field_of(R"({"format":"pbd.objects","version":2,"objects":[]})"), "version");
  EXPECT_EQ(field_of("not json"), "objects");
  EXPECT_THROW((void)api::load_object_catalog("/nonexistent/objects.json"), api::InputError);
}

TEST(HeadStereoRig, IsARectifiedPairLookingAtTheTableInThePapersRange) {
  const auto rig = head_stereo_rig(280, 200);
  EXPECT_EQ(rig.left.width, 280);
  EXPECT_EQ(rig.left.height, 200);
  EXPECT_NEAR(rig.baseline_m(), kHeadBaselineM, 1e-12);
  EXPECT_TRUE(rig.left_from_right.linear().isIdentity(1e-12));
  // The table centre is seen near the image centre, 510-1010 mm away.
  const Eigen::Vector3d c = rig.table_from_left.inverse() * Eigen::Vector3d(0, 0.05, 0);
  EXPECT_GT(c.z(), 0.51);
  EXPECT_LT(c.z(), 1.01);
  const Eigen::Vector2d px = rig.left.project(c);
  EXPECT_NEAR(px.x(), rig.left.cx + rig.left.fx * kHeadBaselineM / 2 / c.z(), 1.0);
  EXPECT_NEAR(px.y(), rig.left.cy, 1.0);
  const auto big = head_stereo_rig(640, 480);
  EXPECT_NEAR(big.left.fx / rig.left.fx, 640.0 / 280.0, 1e-9);
}

TEST(SceneSampler, IsDeterministicAndPlacesObjectsApartOnTheTable) {
  const auto cat = catalog();
  SceneSamplerOptions opt;
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    const Scene a = sample_scene(cat, seed, opt), b = sample_scene(cat, seed, opt);
    ASSERT_EQ(a.objects.size(), b.objects.size());
    EXPECT_GE(static_cast<int>(a.objects.size()), opt.min_objects);
    EXPECT_LE(static_cast<int>(a.objects.size()), opt.max_objects);
    std::set<std::size_t> models;
    for (std::size_t i = 0; i < a.objects.size(); ++i) {
      EXPECT_TRUE(a.objects[i].pose.isApprox(b.objects[i].pose));
      EXPECT_TRUE(models.insert(a.objects[i].model).second) << "an object twice";
      EXPECT_NEAR(a.objects[i].pose.translation().z(), 0, 1e-12);
      EXPECT_TRUE(opt.region.contains(a.objects[i].pose.translation().head<2>()));
      for (std::size_t j = 0; j < i; ++j) {
        const double d =
            (a.objects[i].pose.translation() - a.objects[j].pose.translation()).head<2>().norm();
        EXPECT_GE(d, cat.objects[a.objects[i].model].footprint_radius() +
                         cat.objects[a.objects[j].model].footprint_radius());
      }
    }
  }
}

struct Rendered {
  Scene scene;
  StereoFrame frame;
};

Rendered render_one(std::uint64_t seed, int w, int h, RenderOptions opt = {}) {
  const auto cat = catalog();
  StereoRenderer r(head_stereo_rig(w, h), cat, opt);
  Rendered out;
  out.scene = sample_scene(cat, seed);
  out.frame = r.render(out.scene, seed);
  return out;
}

TEST(StereoRenderer, GroundTruthDepthAndLabelsAreTheSurfacesSeen) {
  const auto cat = catalog();
  const auto rig = head_stereo_rig(280, 200);
  const auto [scene, f] = render_one(3, 280, 200);
  ASSERT_EQ(f.left.width, 280);
  ASSERT_EQ(f.left.channels, 3);
  ASSERT_EQ(f.depth.width, 280);
  ASSERT_EQ(f.ids.height, 200);
  std::map<std::uint16_t, int> count;
  int checked = 0, on_surface = 0;
  for (int v = 0; v < 200; ++v) {
    for (int u = 0; u < 280; ++u) {
      const std::uint16_t id = f.ids.at(u, v);
      ++count[id];
      const float z = f.depth.at(u, v);
      if (id == kNothingId) {
        EXPECT_TRUE(std::isnan(z));
        continue;
      }
      ASSERT_TRUE(std::isfinite(z));
      const Eigen::Vector3d p = rig.table_from_left * rig.left.unproject(u, v, z);
      if (id == kTableId) {
        EXPECT_LE(p.z(), 1e-6);
        EXPECT_GE(p.z(), -0.03 - 1e-6);
      } else if (id == kFloorId) {
        EXPECT_NEAR(p.z(), -scene.table.height_m, 1e-6);
      } else if (id >= kFirstObjectId) {
        // Just behind the surface point (along the ray) is inside the object.
        const auto& po = scene.objects[id - kFirstObjectId];
        const Eigen::Vector3d ray = (p - rig.table_from_left.translation()).normalized();
        ++checked;
        on_surface += cat.objects[po.model].contains(po.pose.inverse() * (p + 5e-4 * ray)) &&
                      !cat.objects[po.model].contains(po.pose.inverse() * (p - 5e-4 * ray));
      }
    }
  }
  EXPECT_GT(count[kTableId], 280 * 200 / 3);
  EXPECT_GT(checked, 500);
  EXPECT_GE(on_surface, checked * 97 / 100);
  ASSERT_EQ(f.objects.size(), scene.objects.size() + (scene.occluder ? 1 : 0));
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    EXPECT_EQ(f.objects[i].id, kFirstObjectId + i);
    EXPECT_EQ(f.objects[i].name, cat.objects[scene.objects[i].model].name);
  }
}

TEST(StereoRenderer, RightImageIsTheLeftShiftedByTheDisparity) {
  // Noise-free: a table pixel at depth z appears in the right image fB/z pixels to the left.
  RenderOptions opt;
  opt.add_noise = false;
  opt.right_truth = true;
  const auto rig = head_stereo_rig(280, 200);
  const auto [scene, f] = render_one(5, 280, 200, opt);
  double diff = 0;
  int n = 0;
  for (int v = 0; v < 200; ++v) {
    for (int u = 60; u < 280; ++u) {
      if (f.ids.at(u, v) != kTableId) continue;
      const double d = rig.disparity_at(f.depth.at(u, v));
      const int ur = static_cast<int>(std::lround(u - d));
      if (ur < 0 || std::abs((u - d) - ur) > 0.15 || f.right_ids.at(ur, v) != kTableId) continue;
      EXPECT_NEAR(f.right_depth.at(ur, v), f.depth.at(u, v), 1e-4);
      for (int c = 0; c < 3; ++c) diff += std::abs(f.left.at(u, v, c) - f.right.at(ur, v, c));
      n += 3;
    }
  }
  ASSERT_GT(n, 3000);
  EXPECT_LT(diff / n, 4.0);
}

TEST(StereoRenderer, NoiseIsSeededAndHasTheGivenSpread) {
  RenderOptions clean;
  clean.add_noise = false;
  const auto a = render_one(7, 280, 200);
  const auto b = render_one(7, 280, 200);
  const auto c = render_one(7, 280, 200, clean);
  EXPECT_EQ(a.frame.left.data, b.frame.left.data);
  EXPECT_EQ(a.frame.right.data, b.frame.right.data);
  double s = 0, s2 = 0;
  for (std::size_t i = 0; i < a.frame.left.data.size(); ++i) {
    const double d = double(a.frame.left.data[i]) - double(c.frame.left.data[i]);
    s += d;
    s2 += d * d;
  }
  const double n = static_cast<double>(a.frame.left.data.size());
  EXPECT_NEAR(s / n, 0.0, 0.1);
  EXPECT_NEAR(std::sqrt(s2 / n), RenderOptions{}.noise.sigma, 0.3);
}

TEST(StereoRenderer, ScreenBoundsGiveTheSameImagesAsThePlainRayCaster) {
  RenderOptions plain;
  plain.screen_bounds = false;
  for (std::uint64_t seed : {11U, 12U}) {
    const auto a = render_one(seed, 280, 200), b = render_one(seed, 280, 200, plain);
    EXPECT_EQ(a.frame.left.data, b.frame.left.data);
    EXPECT_EQ(a.frame.right.data, b.frame.right.data);
    EXPECT_EQ(a.frame.ids.data, b.frame.ids.data);
  }
}

TEST(StereoRenderer, RendersTheOccluderAndBothResolutions) {
  const auto cat = catalog();
  Scene scene = sample_scene(cat, 2);
  scene.occluder = Occluder{};
  StereoRenderer big(head_stereo_rig(640, 480), cat);
  const StereoFrame f = big.render(scene, 1);
  EXPECT_EQ(f.left.width, 640);
  EXPECT_EQ(f.right.height, 480);
  int occluder = 0;
  for (auto id : f.ids.data) occluder += id == kOccluderId;
  EXPECT_GT(occluder, 2000);
  EXPECT_EQ(f.objects.back().id, kOccluderId);
}

TEST(StereoRenderer, RendersAChessboardWithCornersWhereTheyProject) {
  const auto rig = head_stereo_rig(640, 480);
  const auto boards = sample_chessboard_poses(rig, 3, 1);
  ASSERT_EQ(boards.size(), 3U);
  RenderOptions opt;
  opt.add_noise = false;
  StereoRenderer r(rig, catalog(), opt);
  Scene scene;
  scene.table_visible = false;
  scene.chessboard = boards[0];
  const StereoFrame f = r.render(scene);
  // Around each inner corner the four quadrants alternate dark and light.
  const Eigen::Isometry3d left_from_table = rig.table_from_left.inverse();
  for (const auto& c : boards[0].corners()) {
    const Eigen::Vector2d px = rig.left.project(left_from_table * c);
    const auto grey = [&](double du, double dv) {
      return f.left.at(static_cast<int>(std::lround(px.x() + du)),
                       static_cast<int>(std::lround(px.y() + dv)), 1);
    };
    const int a = grey(-3, -3), b = grey(3, -3), cc = grey(-3, 3), d = grey(3, 3);
    EXPECT_GT(std::abs(a - b), 80);
    EXPECT_GT(std::abs(a - cc), 80);
    EXPECT_LT(std::abs(a - d), 40);
  }
  for (auto id : f.ids.data) EXPECT_TRUE(id == kNothingId || id == kChessboardId);
}

TEST(StereoRenderer, RejectsBadInputNamingTheField) {
  auto rig = head_stereo_rig();
  rig.right.fx = 0;
  try {
    StereoRenderer r(rig, catalog());
    FAIL() << "no error";
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "rig.right.fx");
  }
  StereoRenderer r(head_stereo_rig(), catalog());
  Scene s;
  s.objects.push_back({99, Eigen::Isometry3d::Identity()});
  EXPECT_THROW((void)r.render(s), api::InputError);
}

}  // namespace
}  // namespace pbd::sim
