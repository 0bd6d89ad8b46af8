#include "pbd/perception/objects/template_matching.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "pbd/perception/error/error.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::perception {
namespace {

// Points of object 0 of a one-object scene: the true depth plus Gaussian
// noise (sd 2 mm), seen from the head camera (one side only), table frame, at most 400.
std::vector<Eigen::Vector3d> region_points(const sim::StereoFrame& f, const api::StereoRig& rig,
                                           std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0, 0.002);
  std::vector<Eigen::Vector3d> all;
  for (int v = 0; v < f.ids.height; ++v) {
    for (int u = 0; u < f.ids.width; ++u) {
      if (f.ids.at(u, v) != sim::kFirstObjectId) continue;
      const double z = f.depth.at(u, v) + noise(rng);
      all.push_back(rig.table_from_left * rig.left.unproject(u, v, z));
    }
  }
  std::vector<Eigen::Vector3d> out;
  const std::size_t stride = std::max<std::size_t>(1, all.size() / 400);
  for (std::size_t i = 0; i < all.size(); i += stride) out.push_back(all[i]);
  return out;
}

TEST(TemplateMatching, SamplesTemplateSurfacesWithoutInnerFaces) {
  const auto cat = api::load_object_catalog(api::default_object_catalog_path());
  const auto bottle = sample_template(cat.objects[cat.index_of("bottle")], 0.005);
  ASSERT_GT(bottle.points.size(), 300U);
  for (std::size_t k = 0; k < bottle.points.size(); ++k) {
    EXPECT_NEAR(bottle.normals[k].norm(), 1.0, 1e-9);
    EXPECT_FALSE(
        cat.objects[cat.index_of("bottle")].contains(bottle.points[k] + 1e-3 * bottle.normals[k]));
  }
  EXPECT_THROW((void)sample_template(cat.objects[0], 0.0), PerceptionError);
}

// Table 3: on noisy one-sided rendered views, started 1.5 cm off the true
// position, every object's own template has the best likelihood.
TEST(TemplateMatching, ShapeHistogramDiagonalComesOutBest) {
  const auto rig = sim::head_stereo_rig(280, 200);
  const auto cat = api::load_object_catalog(api::default_object_catalog_path());
  const sim::StereoRenderer renderer(rig, cat);
  TemplateMatchOptions opt;
  opt.iterations = 20;
  const TemplateMatcher matcher(cat.objects, opt);
  const Eigen::Vector3d camera = rig.table_from_left.translation();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> ux(-0.2, 0.2), uy(-0.05, 0.25), yaw(0, 6.283),
      off(-0.015, 0.015);
  int right = 0, total = 0;
  for (std::size_t k = 0; k < cat.objects.size(); ++k) {
    for (int rep = 0; rep < 2; ++rep) {
      sim::Scene scene;
      sim::PlacedObject o;
      o.model = k;
      o.pose.translation() = Eigen::Vector3d(ux(rng), uy(rng), 0);
      o.pose.linear() = Eigen::AngleAxisd(yaw(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
      scene.objects.push_back(o);
      const auto f = renderer.render(scene, 300 + k);
      const auto region = region_points(f, rig, rng);
      const Eigen::Vector3d start = o.pose.translation() + Eigen::Vector3d(off(rng), off(rng), 0);
      const auto h = matcher.shape_histogram(region, start, camera);
      const auto best = static_cast<std::size_t>(std::min_element(h.begin(), h.end()) - h.begin());
      std::printf("%-7s", cat.objects[k].name.c_str());
      for (double x : h) std::printf(" %6.2f", 1000 * x);
      std::printf("  -> %s\n", cat.objects[best].name.c_str());
      right += best == k ? 1 : 0;
      ++total;
      const auto m = matcher.match(k, region, start, camera);
      EXPECT_LT((m.table_from_object.translation() - o.pose.translation()).head<2>().norm(), 0.015)
          << cat.objects[k].name;
    }
  }
  EXPECT_EQ(right, total);
  EXPECT_THROW((void)matcher.shape_histogram({}, camera, camera), PerceptionError);
}

// The grid's lookups are exact near the surface and the k-d tree's beyond:
// the reported RMSE is the plain one, each region point to its nearest
// template sample by brute force at the fitted pose, for every template
// (good fits and bad ones, whose points lie far from the surface). A second
// matcher over the same catalogue (sharing the grids) gives the same match.
TEST(TemplateMatching, RmseIsThePlainNearestSampleDistance) {
  const auto rig = sim::head_stereo_rig(280, 200);
  const auto cat = api::load_object_catalog(api::default_object_catalog_path());
  const sim::StereoRenderer renderer(rig, cat);
  const TemplateMatcher matcher(cat.objects);
  const Eigen::Vector3d camera = rig.table_from_left.translation();
  std::mt19937_64 rng(12);
  for (std::size_t k : {cat.index_of("pack"), cat.index_of("cup"), cat.index_of("plate")}) {
    sim::Scene scene;
    sim::PlacedObject o;
    o.model = k;
    o.pose.translation() = Eigen::Vector3d(0.05, 0.1, 0);
    scene.objects.push_back(o);
    const auto region = region_points(renderer.render(scene, 400 + k), rig, rng);
    const auto matches =
        matcher.match_all(region, o.pose.translation() + Eigen::Vector3d(0.01, -0.01, 0), camera);
    for (std::size_t t = 0; t < matches.size(); ++t) {
      const auto& points = matcher.templates()[t].points;
      double sq = 0;
      for (const auto& p : region) {
        const Eigen::Vector3d q = matches[t].table_from_object.inverse() * p;
        double best = std::numeric_limits<double>::infinity();
        for (const auto& s : points) best = std::min(best, (s - q).squaredNorm());
        sq += best;
      }
      EXPECT_NEAR(matches[t].rmse_m, std::sqrt(sq / static_cast<double>(region.size())), 1e-9)
          << cat.objects[k].name << " / " << cat.objects[t].name;
    }
    const TemplateMatcher again(cat.objects);
    EXPECT_EQ(again.match(k, region, o.pose.translation(), camera).table_from_object.matrix(),
              matcher.match(k, region, o.pose.translation(), camera).table_from_object.matrix());
  }
}

}  // namespace
}  // namespace pbd::perception
