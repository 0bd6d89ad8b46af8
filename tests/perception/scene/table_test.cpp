#include "pbd/perception/scene/table.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "pbd/perception/error/error.hpp"
#include "pbd/perception/scene/evaluation.hpp"
#include "pbd/perception/stereo/depth.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::perception {
namespace {

struct Fixture {
  api::StereoRig rig = sim::head_stereo_rig(280, 200);
  api::ObjectCatalog cat = api::load_object_catalog(api::default_object_catalog_path());
  sim::StereoRenderer renderer{rig, cat};
  StereoDepth depth{rig};
};

// The region whose mask best overlaps the object's ground-truth mask (pixels
// in range only), and that IoU.
std::pair<const ObjectRegion*, double> best_region(const TableScene& s, const sim::StereoFrame& f,
                                                   std::uint16_t id) {
  api::ImageGray8 truth = label_mask(f.ids, id);
  for (std::size_t i = 0; i < truth.data.size(); ++i) {
    if (!(f.depth.data[i] >= 0.51f && f.depth.data[i] <= 1.01f)) truth.data[i] = 0;
  }
  std::pair<const ObjectRegion*, double> best{nullptr, 0.0};
  for (const auto& r : s.objects) {
    const double iou = mask_iou(r.mask, truth);
    if (iou > best.second) best = {&r, iou};
  }
  return best;
}

TEST(TableSegmenter, FindsTheTableAndOneRegionPerObject) {
  Fixture fx;
  for (const auto method :
       {TableMethod::kRansac, TableMethod::kKnownGeometry}) {  // (organised clustering)
    TableOptions opt;
    opt.method = method;
    const TableSegmenter seg(opt);
    double iou_sum = 0;
    int objects = 0;
    for (std::uint64_t seed : {200U, 201U, 202U}) {
      sim::Scene scene = sim::sample_scene(fx.cat, seed);
      scene.occluder.reset();
      const auto f = fx.renderer.render(scene, seed);
      const DepthFrame d = fx.depth.compute(f.left, f.right);
      PointCloud c;
      depth_to_cloud(d.depth, f.left, fx.rig, c);
      const TableScene s = seg.segment(c);
      EXPECT_LT(std::acos(s.table.normal.z()), 0.02);
      EXPECT_NEAR(s.table.offset, 0.0, 0.004);
      EXPECT_GT(s.table.inliers, c.valid_count() / 2);
      for (std::size_t i = 0; i < scene.objects.size(); ++i) {
        const auto& model = fx.cat.objects[scene.objects[i].model];
        const auto id = static_cast<std::uint16_t>(sim::kFirstObjectId + i);
        int px = 0;
        for (std::size_t p = 0; p < f.ids.data.size(); ++p)
          px += f.ids.data[p] == id && f.depth.data[p] >= 0.51f ? 1 : 0;
        if (px < 150) continue;  // hardly in view
        ++objects;
        const auto [best, iou] = best_region(s, f, id);
        iou_sum += iou;
        EXPECT_GT(iou, 0.5) << model.name << " seed " << seed;
        // The object's region (the one that best overlaps its true mask, not the
        // one nearest to its pose: a small piece of a neighbour seen past it can
        // lie nearer): its centroid lies over the object's footprint.
        ASSERT_NE(best, nullptr);
        const Eigen::Vector3d at = scene.objects[i].pose.translation();
        EXPECT_LT((best->centroid - at).head<2>().norm(), model.footprint_radius() + 0.01)
            << model.name;
        // Stereo fattens silhouettes by a pixel or two (bleed above a top edge) and
        // misses thin tops (the bottle's neck): the height is right to a few cm.
        EXPECT_LE(best->extent.max().z(), model.bounds().max().z() + 0.035) << model.name;
        EXPECT_GE(best->extent.max().z(), model.bounds().max().z() - 0.035) << model.name;
        EXPECT_GT(best->points, 20U);
        EXPECT_LE(best->pixels.min().x(), best->pixels.max().x());
      }
    }
    ASSERT_GT(objects, 8);
    EXPECT_GT(iou_sum / objects, 0.75);
  }
}

TEST(TableSegmenter, OrganisedClusteringAgreesWithPclsKdTreeClustering) {
  Fixture fx;
  TableOptions kd;
  kd.clustering = Clustering::kKdTree;
  const TableSegmenter fast, reference(kd);
  for (std::uint64_t seed : {210U, 211U, 212U}) {
    const auto f = fx.renderer.render(sim::sample_scene(fx.cat, seed), seed);
    PointCloud c;
    depth_to_cloud(fx.depth.compute(f.left, f.right).depth, f.left, fx.rig, c);
    const TableScene a = fast.segment(c), b = reference.segment(c);
    EXPECT_EQ(a.object_points, b.object_points);
    // Every big reference region has a fast region covering it.
    for (const auto& rb : b.objects) {
      if (rb.points < 200) continue;
      double best = 0;
      for (const auto& ra : a.objects) best = std::max(best, mask_iou(ra.mask, rb.mask));
      EXPECT_GT(best, 0.9) << "seed " << seed << ", region of " << rb.points << " points";
    }
  }
}

TEST(TableSegmenter, RejectsAnEmptyCloudAndACloudWithoutATable) {
  const TableSegmenter seg;
  PointCloud empty;
  try {
    (void)seg.segment(empty);
    FAIL();
  } catch (const PerceptionError& e) {
    EXPECT_EQ(e.code(), ErrorCode::kEmptyCloud);
  }
  // A wall (a vertical plane) in front of the camera: no horizontal plane.
  const auto rig = sim::head_stereo_rig(280, 200);
  api::DepthImage wall(280, 200, 1, std::numeric_limits<float>::quiet_NaN());
  api::ImageRgb8 colour(280, 200, 3, 100);
  PointCloud c;
  // Depth of a vertical plane y = 0.2 in the table frame, seen by the head camera.
  const Eigen::Isometry3d tl = rig.table_from_left;
  for (int v = 0; v < 200; ++v) {
    for (int u = 0; u < 280; ++u) {
      const Eigen::Vector3d ray = tl.linear() * rig.left.unproject(u, v, 1.0);
      const double z = (0.2 - tl.translation().y()) / ray.y();
      if (z > 0 && (tl.translation() + z * ray).z() > 0.05) wall.at(u, v) = static_cast<float>(z);
    }
  }
  depth_to_cloud(wall, colour, rig, c);
  ASSERT_GT(c.valid_count(), 1000U);
  try {
    (void)seg.segment(c);
    FAIL();
  } catch (const PerceptionError& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNoTable);
  }
  TableOptions bad;
  bad.cluster_tolerance_m = 0;
  EXPECT_THROW(TableSegmenter{bad}, PerceptionError);
}

}  // namespace
}  // namespace pbd::perception
