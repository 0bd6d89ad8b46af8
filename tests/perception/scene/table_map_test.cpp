#include "pbd/perception/scene/table_map.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "pbd/perception/error/error.hpp"
#include "pbd/perception/objects/pictures.hpp"
#include "pbd/perception/scene/cloud.hpp"
#include "pbd/perception/scene/evaluation.hpp"
#include "pbd/perception/scene/octree_access.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::perception {
namespace {

struct Frames {
  api::StereoRig rig = sim::head_stereo_rig(280, 200);
  api::ObjectCatalog cat = api::load_object_catalog(api::default_object_catalog_path());
  sim::StereoRenderer renderer{rig, cat};

  // The ground-truth depth of `scene` as a cloud (range-gated to 0.51-1.01 m).
  PointCloud cloud(const sim::Scene& scene) const {
    sim::StereoFrame f = renderer.render(scene, 1);
    for (auto& z : f.depth.data) {
      if (z > 1.01f) z = std::numeric_limits<float>::infinity();  // seen beyond the range
      if (!(z >= 0.51f)) z = std::numeric_limits<float>::quiet_NaN();
    }
    PointCloud c;
    depth_to_cloud(f.depth, f.left, rig, c);
    return c;
  }
};

// Every leaf voxel of the tree (pruned nodes expanded) with its log-odds.
std::map<std::tuple<int, int, int>, float> leaves(const TableMap& m) {
  const octomap::OcTree& t = OctreeAccess::tree(m);
  std::map<std::tuple<int, int, int>, float> out;
  for (auto it = t.begin_leafs(), end = t.end_leafs(); it != end; ++it) {
    const auto k = it.getIndexKey();
    const int edge = 1 << (t.getTreeDepth() - it.getDepth());
    for (int z = 0; z < edge; ++z)
      for (int y = 0; y < edge; ++y)
        for (int x = 0; x < edge; ++x) out[{k[0] + x, k[1] + y, k[2] + z}] = it->getLogOdds();
  }
  return out;
}

TEST(TableMap, ExactModeLeavesTheTreeOfInsertPointCloud) {
  Frames fr;
  TableMapOptions opt;
  opt.discretize = false;
  opt.resolution_m = 0.02;  // a coarse map keeps the leaf comparison quick
  TableMap fast(opt), reference(opt);
  for (std::uint64_t seed :
       {1U, 2U, 3U}) {  // different scenes into the same map: hits, misses and clamping
    const PointCloud c = fr.cloud(sim::sample_scene(fr.cat, seed));
    fast.insert(c.valid_points(), c.sensor_origin());
    reference.insert_reference(c.valid_points(), c.sensor_origin());
  }
  const auto a = leaves(fast), b = leaves(reference);
  EXPECT_EQ(a.size(), b.size());
  std::size_t differ = 0;
  for (const auto& [k, v] : b) {
    const auto it = a.find(k);
    differ += (it == a.end() || it->second != v) ? 1 : 0;
  }
  EXPECT_EQ(differ, 0U);
  EXPECT_GT(fast.occupied_count(), 1000U);
  EXPECT_EQ(fast.occupied_count(), reference.occupied_count());
}

TEST(TableMap, DiscretisedUpdateAgreesWithInsertPointCloudAtOneCentimetre) {
  Frames fr;
  TableMap fast, reference;  // 1 cm, discretised
  const sim::Scene scene = sim::sample_scene(fr.cat, 4);
  for (int i = 0; i < 3; ++i) {
    const PointCloud c = fr.cloud(scene);
    fast.insert(c.valid_points(), c.sensor_origin());
    reference.insert_reference(c.valid_points(), c.sensor_origin());
  }
  const VoxelAgreement agree =
      compare_voxels(fast.occupied_voxels(), reference.occupied_voxels(), 0);
  EXPECT_GE(agree.precision(), 0.99);
  EXPECT_GE(agree.recall(), 0.99);
}

TEST(TableMap, OccupiedVoxelsAreWhereTheObjectsAre) {
  Frames fr;
  const sim::Scene scene = sim::sample_scene(fr.cat, 6);
  TableMap map;
  map.insert(fr.cloud(scene));
  ASSERT_FALSE(scene.objects.empty());
  for (const auto& o : scene.objects) {
    const auto& model = fr.cat.objects[o.model];
    const Eigen::Vector3d top = o.pose * Eigen::Vector3d(0, 0, model.bounds().max().z() - 0.003);
    // Something is occupied around the object's top; the air 10 cm above it is free or unknown,
    // never occupied.
    Eigen::AlignedBox3d around(top - Eigen::Vector3d(0.03, 0.03, 0.02),
                               top + Eigen::Vector3d(0.03, 0.03, 0.02));
    EXPECT_TRUE(map.any_occupied(around)) << model.name;
    EXPECT_NE(map.occupancy(top + Eigen::Vector3d(0, 0, 0.1)), Occupancy::kOccupied) << model.name;
  }
  // The air between the camera and the table centre has been seen through.
  EXPECT_EQ(map.occupancy(Eigen::Vector3d(0, -0.2, 0.3)), Occupancy::kFree);
  EXPECT_FALSE(map.any_occupied(Eigen::AlignedBox3d(Eigen::Vector3d(-0.05, -0.25, 0.28),
                                                    Eigen::Vector3d(0.05, -0.15, 0.32))));
  EXPECT_TRUE(map.any_occupied(Eigen::AlignedBox3d(Eigen::Vector3d(-0.05, -0.25, 0.28),
                                                   Eigen::Vector3d(0.05, -0.15, 0.32)),
                               true) ||
              map.occupancy(Eigen::Vector3d(0, -0.2, 0.3)) == Occupancy::kFree);
  EXPECT_EQ(map.occupancy(Eigen::Vector3d(0, 0, -0.3)), Occupancy::kUnknown);  // under the table
}

TEST(TableMap, PictureShowsTheOccupiedColumnsFromAboveAndTheFront) {
  // A 10 cm table patch at z = 0 and a 2 cm block 4 cm high on it, at 1 cm.
  std::vector<Eigen::Vector3f> pts;
  for (float x = 0.0005f; x < 0.1f; x += 0.005f) {
    for (float y = 0.0005f; y < 0.1f; y += 0.005f) pts.emplace_back(x, y, 0.0005f);
  }
  for (float x = 0.0405f; x < 0.06f; x += 0.005f) {
    for (float y = 0.0405f; y < 0.06f; y += 0.005f) pts.emplace_back(x, y, 0.0405f);
  }
  TableMap map;
  map.insert(pts, Eigen::Vector3d(0.05, 0.05, 0.5));
  const int px = 3;
  const auto im = octomap_picture(map, px);
  // Occupied voxels span x, y in [0, 9] and z in [0, 4]: one voxel of margin each side.
  ASSERT_EQ(im.width, 12 * px);
  ASSERT_EQ(im.height, (12 + 7) * px + 4 * px);
  const auto rgb = [&](int u, int v) {
    return Eigen::Vector3i(im.at(u, v, 0), im.at(u, v, 1), im.at(u, v, 2));
  };
  // Top view: voxel (i, j) is at column (i + 1), row (11 - (j + 1)) of voxels.
  const auto top = [&](int i, int j) { return rgb((i + 1) * px + 1, (11 - (j + 1)) * px + 1); };
  const Eigen::Vector3i table = top(1, 8), block = top(4, 4), outside = rgb(1, 1);
  EXPECT_EQ(outside, Eigen::Vector3i(255, 255, 255));
  EXPECT_LT(table.x(), 60) << "the table is drawn dark (low)";
  EXPECT_GT(block.x(), 200) << "the block's top is drawn yellow (the highest)";
  // Front view: the block's voxel column at z = 4 is filled, the air above the table at x = 1 is
  // not.
  const int front0 = 12 * px + 4 * px;
  const auto front = [&](int i, int k) {
    return rgb((i + 1) * px + 1, front0 + (6 - (k + 1)) * px + 1);
  };
  EXPECT_NE(front(4, 4), Eigen::Vector3i(255, 255, 255));
  EXPECT_EQ(front(1, 4), Eigen::Vector3i(255, 255, 255));
  EXPECT_THROW((void)octomap_picture(map, 0), PerceptionError);
  EXPECT_EQ(octomap_picture(TableMap()).width, 1);
}

TEST(TableMap, AnObjectThatMovesIsClearedFromWhereItWas) {
  Frames fr;
  sim::Scene scene;
  scene.objects.push_back({fr.cat.index_of("rice"), Eigen::Isometry3d::Identity()});
  scene.objects[0].pose.translation() = Eigen::Vector3d(-0.15, 0.05, 0);
  TableMap map;
  for (int i = 0; i < 5; ++i) map.insert(fr.cloud(scene));
  const Eigen::AlignedBox3d old_box(Eigen::Vector3d(-0.22, 0.02, 0.02),
                                    Eigen::Vector3d(-0.08, 0.08, 0.2));
  ASSERT_TRUE(map.any_occupied(old_box));
  scene.objects[0].pose.translation() = Eigen::Vector3d(0.15, 0.1, 0);
  int frames = 0;
  while (map.any_occupied(old_box) && frames < 30) {
    map.insert(fr.cloud(scene));
    ++frames;
  }
  EXPECT_LT(frames, 30) << "the old place never cleared";
  EXPECT_TRUE(map.any_occupied(
      Eigen::AlignedBox3d(Eigen::Vector3d(0.08, 0.07, 0.02), Eigen::Vector3d(0.22, 0.13, 0.2))));
  // clear_box empties a region at once.
  const Eigen::AlignedBox3d new_box(Eigen::Vector3d(0.07, 0.06, 0.005),
                                    Eigen::Vector3d(0.23, 0.14, 0.22));
  map.clear_box(new_box);
  EXPECT_FALSE(map.any_occupied(new_box));
  EXPECT_EQ(map.occupancy(new_box.center()), Occupancy::kFree);
}

TEST(TableMap, SavesAndLoadsBtAndOtAndFeedsAnOcTree) {
  Frames fr;
  TableMapOptions opt;
  opt.resolution_m = 0.015;
  TableMap map(opt);
  map.insert(fr.cloud(sim::sample_scene(fr.cat, 8)));
  const auto occupied = map.occupied_voxels();
  const std::set<std::tuple<int, int, int>> want = [&] {
    std::set<std::tuple<int, int, int>> s;
    for (const auto& k : occupied) s.insert({k.x(), k.y(), k.z()});
    return s;
  }();
  for (const char* ext : {".bt", ".ot"}) {
    const std::string path = testing::TempDir() + "/table" + ext;
    map.save(path);
    const TableMap back = TableMap::load(path);
    EXPECT_DOUBLE_EQ(back.resolution(), 0.015);
    std::set<std::tuple<int, int, int>> got;
    for (const auto& k : back.occupied_voxels()) got.insert({k.x(), k.y(), k.z()});
    EXPECT_EQ(got, want) << ext;
  }
  // Planning reads the binary stream straight into an octomap::OcTree.
  std::stringstream ss;
  map.write_binary(ss);
  octomap::OcTree tree(0.1);
  ASSERT_TRUE(tree.readBinary(ss));
  EXPECT_DOUBLE_EQ(tree.getResolution(), 0.015);
  const auto copy = OctreeAccess::copy(map);
  EXPECT_EQ(copy->size(), map.node_count());
  EXPECT_THROW(map.save(testing::TempDir() + "/table.png"), PerceptionError);
  EXPECT_THROW((void)TableMap::load("/nonexistent.bt"), PerceptionError);
}

TEST(TableMap, RejectsBadInput) {
  TableMap map;
  try {
    map.insert(std::vector<Eigen::Vector3f>{}, Eigen::Vector3d::Zero());
    FAIL();
  } catch (const PerceptionError& e) {
    EXPECT_EQ(e.code(), ErrorCode::kEmptyCloud);
  }
  TableMapOptions bad;
  bad.resolution_m = 0;
  EXPECT_THROW(TableMap{bad}, PerceptionError);
  bad = {};
  bad.prob_hit = 0.4;
  EXPECT_THROW(TableMap{bad}, PerceptionError);
}

}  // namespace
}  // namespace pbd::perception
