// Octomap update of one 280x200 depth frame (the depth pipeline's cloud of a
// rendered scene) into an empty tree and into a tree that has seen the scene
// (steady state), against plain OcTree::insertPointCloud in the same run, at
// 1 cm and 5 mm; with the share of occupied voxels both agree on after a
// sequence of frames in which an object moves. Goal: <= 0.2x the time with
// >= 99 % of occupied voxels the same at 1 cm.

#include <benchmark/benchmark.h>

#include <octomap/OcTree.h>
#include <cstdio>

#include "pbd/perception/scene/cloud.hpp"
#include "pbd/perception/scene/evaluation.hpp"
#include "pbd/perception/scene/table_map.hpp"
#include "pbd/perception/stereo/depth.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "ratio_reporter.hpp"

namespace {

using namespace pbd;

struct Data {
  std::vector<perception::PointCloud> clouds;  // one scene, an object moving
};

const Data& data() {
  static const Data d = [] {
    Data out;
    const auto rig = sim::head_stereo_rig(280, 200);
    const auto cat = api::load_object_catalog(api::default_object_catalog_path());
    const sim::StereoRenderer r(rig, cat);
    perception::StereoDepth sd(rig);
    sim::Scene scene = sim::sample_scene(cat, 1003);
    for (int i = 0; i < 6; ++i) {
      if (!scene.objects.empty())
        scene.objects[0].pose.translation().x() += 0.03;  // the first object slides
      const auto f = r.render(scene, static_cast<std::uint64_t>(i));
      perception::PointCloud c;
      perception::depth_to_cloud(sd.compute(f.left, f.right).depth, f.left, rig, c);
      out.clouds.push_back(std::move(c));
    }
    return out;
  }();
  return d;
}

double resolution(const benchmark::State& state) {
  return static_cast<double>(state.range(0)) / 1000.0;
}

void BM_TableMapInsert(benchmark::State& state) {
  const auto& c = data().clouds[0];
  const auto pts = c.valid_points();
  perception::TableMapOptions o;
  o.resolution_m = resolution(state);
  const bool steady = state.range(1) != 0;
  for (auto _ : state) {
    state.PauseTiming();
    auto map = std::make_unique<perception::TableMap>(o);
    if (steady) map->insert(pts, c.sensor_origin());
    state.ResumeTiming();
    map->insert(pts, c.sensor_origin());
    state.PauseTiming();
    map.reset();
    state.ResumeTiming();
  }
}

void BM_InsertPointCloud(benchmark::State& state) {
  const auto& c = data().clouds[0];
  octomap::Pointcloud pc;
  for (const auto& p : c.valid_points()) pc.push_back(p.x(), p.y(), p.z());
  const octomap::point3d origin(static_cast<float>(c.sensor_origin().x()),
                                static_cast<float>(c.sensor_origin().y()),
                                static_cast<float>(c.sensor_origin().z()));
  const bool steady = state.range(1) != 0;
  for (auto _ : state) {
    state.PauseTiming();
    auto tree = std::make_unique<octomap::OcTree>(resolution(state));
    if (steady) tree->insertPointCloud(pc, origin);
    state.ResumeTiming();
    tree->insertPointCloud(pc, origin);
    state.PauseTiming();
    tree.reset();
    state.ResumeTiming();
  }
}

BENCHMARK(BM_TableMapInsert)
    ->Args({10, 0})
    ->Args({10, 1})
    ->Args({5, 0})
    ->Args({5, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_InsertPointCloud)
    ->Args({10, 0})
    ->Args({10, 1})
    ->Args({5, 0})
    ->Args({5, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

perception::VoxelAgreement agreement(double res) {
  perception::TableMapOptions o;
  o.resolution_m = res;
  perception::TableMap fast(o), plain(o);
  for (const auto& c : data().clouds) {
    const auto pts = c.valid_points();
    fast.insert(pts, c.sensor_origin());
    plain.insert_reference(pts, c.sensor_origin());
  }
  return perception::compare_voxels(fast.occupied_voxels(), plain.occupied_voxels(), 0);
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  pbd::bench::RatioReporter rec;
  benchmark::RunSpecifiedBenchmarks(&rec);
  benchmark::Shutdown();
  std::printf(
      "\noctomap update of one 280x200 frame (%zu points) vs plain OcTree::insertPointCloud:\n",
      data().clouds[0].valid_count());
  for (int mm : {10, 5}) {
    for (int steady : {0, 1}) {
      char ours_name[64], base_name[64];  // (snprintf: GCC 12 warns falsely on std::string + here)
      std::snprintf(ours_name, sizeof ours_name, "BM_TableMapInsert/%d/%d/real_time", mm, steady);
      std::snprintf(base_name, sizeof base_name, "BM_InsertPointCloud/%d/%d/real_time", mm, steady);
      const double ours = rec.time(ours_name), base = rec.time(base_name);
      if (ours <= 0 || base <= 0) continue;
      std::printf("  %2d mm, %-12s: %.2f ms vs %.2f ms: ratio %.3f (goal <= 0.2)\n", mm,
                  steady ? "steady state" : "empty tree", ours, base, ours / base);
    }
    const auto a = agreement(mm / 1000.0);
    std::printf(
        "  %2d mm: occupied voxels after %zu frames (an object moving): %zu vs %zu; %.2f %% of "
        "ours are the "
        "plain map's, %.2f %% of its are ours (goal >= 99 %%)\n",
        mm, data().clouds.size(), a.estimated, a.truth, 100 * a.precision(), 100 * a.recall());
  }
  return 0;
}
