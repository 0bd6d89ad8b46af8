// 3D template matching (perception/template_matching.hpp) against
// pcl::IterativeClosestPoint on the same template/region pairs (each
// catalogue object's own template against a noisy one-sided rendered view
// of it), from the same start (1.5 cm off, yaw 0), in one run. Prints the
// time ratio (goal <= 0.3) and the RMSE of both (region points to the
// fitted template).

#include <benchmark/benchmark.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <chrono>
#include <cstdio>
#include <random>

#include "pbd/perception/objects/template_matching.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"
#include "ratio_reporter.hpp"

namespace {

using namespace pbd;
using Cloud = pcl::PointCloud<pcl::PointXYZ>;

constexpr int kIcpIterations = 20;  // ICP's iterations, the matcher's most

Cloud::Ptr to_pcl(const std::vector<Eigen::Vector3d>& pts) {
  auto c = std::make_shared<Cloud>();
  for (const auto& p : pts)
    c->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                               static_cast<float>(p.z())));
  return c;
}

struct Pair {
  std::size_t model = 0;
  std::vector<Eigen::Vector3d> region;  // table frame
  Eigen::Vector3d start;
  Eigen::Isometry3d truth;  // the object's pose, table frame
};

struct Data {
  api::ObjectCatalog cat = api::load_object_catalog(api::default_object_catalog_path());
  api::StereoRig rig = sim::head_stereo_rig(280, 200);
  Eigen::Vector3d camera;
  std::vector<Pair> pairs;
  std::unique_ptr<perception::TemplateMatcher> matcher;
  double build_s = 0;  // the matcher's construction (the process's first), s
  Data() {
    perception::TemplateMatchOptions opt;
    opt.iterations = kIcpIterations;
    opt.yaw_starts = 1;  // the same single start as ICP
    const auto t0 = std::chrono::steady_clock::now();
    matcher = std::make_unique<perception::TemplateMatcher>(cat.objects, opt);
    build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    camera = rig.table_from_left.translation();
    const sim::StereoRenderer renderer(rig, cat);
    std::mt19937_64 rng(21);
    std::uniform_real_distribution<double> ux(-0.2, 0.2), uy(-0.05, 0.25), yaw(-0.3, 0.3),
        off(-0.015, 0.015);
    std::normal_distribution<double> noise(0, 0.002);
    for (std::size_t k = 0; k < cat.objects.size(); ++k) {
      sim::Scene scene;
      sim::PlacedObject o;
      o.model = k;
      o.pose.translation() = Eigen::Vector3d(ux(rng), uy(rng), 0);
      o.pose.linear() = Eigen::AngleAxisd(yaw(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
      scene.objects.push_back(o);
      const auto f = renderer.render(scene, 700 + k);
      Pair p;
      p.model = k;
      std::vector<Eigen::Vector3d> all;
      for (int v = 0; v < f.ids.height; ++v) {
        for (int u = 0; u < f.ids.width; ++u) {
          if (f.ids.at(u, v) == sim::kFirstObjectId)
            all.push_back(rig.table_from_left *
                          rig.left.unproject(u, v, f.depth.at(u, v) + noise(rng)));
        }
      }
      const std::size_t stride = std::max<std::size_t>(1, all.size() / 400);
      for (std::size_t i = 0; i < all.size(); i += stride) p.region.push_back(all[i]);
      p.truth = o.pose;
      p.start = o.pose.translation() + Eigen::Vector3d(off(rng), off(rng), 0);
      pairs.push_back(std::move(p));
    }
  }
};

const Data& data() {
  static const Data d;
  return d;
}

// ICP set-up per pair: source = region moved into the start's object frame, target = template
// (object frame).
struct IcpPair {
  Cloud::Ptr source, target;
};

std::vector<IcpPair> icp_pairs() {
  const auto& d = data();
  std::vector<IcpPair> out;
  for (const auto& p : d.pairs) {
    Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
    start.translation() = Eigen::Vector3d(p.start.x(), p.start.y(), 0);
    std::vector<Eigen::Vector3d> local;
    for (const auto& q : p.region) local.push_back(start.inverse() * q);
    out.push_back({to_pcl(local), to_pcl(d.matcher->templates()[p.model].points)});
  }
  return out;
}

void BM_TemplateMatching(benchmark::State& state) {
  const auto& d = data();
  for (auto _ : state) {
    for (const auto& p : d.pairs)
      benchmark::DoNotOptimize(d.matcher->match(p.model, p.region, p.start, d.camera).likelihood);
  }
}
BENCHMARK(BM_TemplateMatching)->Unit(benchmark::kMillisecond)->UseRealTime();

void configure(pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>& icp) {
  icp.setMaximumIterations(kIcpIterations);
  icp.setMaxCorrespondenceDistance(0.06);
  icp.setTransformationEpsilon(1e-10);
}

void BM_PclIcp(benchmark::State& state) {
  const auto pairs = icp_pairs();
  std::vector<pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>> icps(pairs.size());
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    configure(icps[i]);
    icps[i].setInputTarget(pairs[i].target);  // the template's tree is built once, as the matcher's
  }
  Cloud out;
  for (auto _ : state) {
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      icps[i].setInputSource(pairs[i].source);
      icps[i].align(out);
      benchmark::DoNotOptimize(out.size());
    }
  }
}
BENCHMARK(BM_PclIcp)->Unit(benchmark::kMillisecond)->UseRealTime();

// RMS distance of `pts` to the nearest point of `tree`.
double rms(const Cloud& pts, const pcl::KdTreeFLANN<pcl::PointXYZ>& tree) {
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  double s = 0;
  for (const auto& p : pts) {
    tree.nearestKSearch(p, 1, idx, d2);
    s += d2[0];
  }
  return std::sqrt(s / static_cast<double>(pts.size()));
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  pbd::bench::RatioReporter rec;
  benchmark::RunSpecifiedBenchmarks(&rec);
  benchmark::Shutdown();
  const auto& d = data();
  const auto pairs = icp_pairs();
  // Both RMSEs the same way: the region's points moved into the template's
  // frame by the fitted pose, each to its nearest template sample (the
  // samples both methods fit to), over the same k-d tree. ICP's RMSE after
  // more iterations and that of the true pose show how far 20 iterations
  // leave each from converged.
  double ours_sq = 0, icp_sq = 0, icp_long_sq = 0, true_sq = 0;
  std::printf("\nRMSE per pair (mm): pbd, PCL ICP 20 / 60 iterations, true pose\n");
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const auto& p = d.pairs[i];
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(pairs[i].target);
    auto rmse_at = [&](const Eigen::Isometry3d& table_from_object) {
      std::vector<Eigen::Vector3d> local;
      for (const auto& q : p.region) local.push_back(table_from_object.inverse() * q);
      return rms(*to_pcl(local), tree);
    };
    auto icp_rmse = [&](int iterations) {
      pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
      configure(icp);
      icp.setMaximumIterations(iterations);
      icp.setInputTarget(pairs[i].target);
      icp.setInputSource(pairs[i].source);
      Cloud out;
      icp.align(out);
      Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
      start.translation() = Eigen::Vector3d(p.start.x(), p.start.y(), 0);
      return rmse_at(start *
                     Eigen::Isometry3d(icp.getFinalTransformation().cast<double>()).inverse());
    };
    const auto m = d.matcher->match(p.model, p.region, p.start, d.camera);
    const double ours = rmse_at(m.table_from_object), icp = icp_rmse(kIcpIterations),
                 icp_long = icp_rmse(3 * kIcpIterations), truth = rmse_at(p.truth);
    std::printf("  %-7s %.2f (%2d iterations)  %.2f / %.2f  %.2f\n",
                d.cat.objects[p.model].name.c_str(), 1000 * ours, m.iterations, 1000 * icp,
                1000 * icp_long, 1000 * truth);
    ours_sq += ours * ours, icp_sq += icp * icp, icp_long_sq += icp_long * icp_long,
        true_sq += truth * truth;
  }
  const double n = static_cast<double>(pairs.size());
  const double ours = rec.time("BM_TemplateMatching/real_time"),
               base = rec.time("BM_PclIcp/real_time");
  std::printf(
      "\n3D template matching vs pcl::IterativeClosestPoint, 8 template/region pairs (<= 400 "
      "points, at most 20 iterations, one start):\n");
  if (ours > 0 && base > 0) {
    std::printf(
        "  pbd %.2f ms, PCL ICP %.2f ms: ratio %.2f (goal <= 0.3); RMSE %.2f mm vs %.2f mm (ICP "
        "after 60 iterations %.2f mm; true poses %.2f mm)\n",
        ours, base, ours / base, 1000 * std::sqrt(ours_sq / n), 1000 * std::sqrt(icp_sq / n),
        1000 * std::sqrt(icp_long_sq / n), 1000 * std::sqrt(true_sq / n));
  }
  std::printf("  (the matcher's %zu templates sampled and their grids built in %.3f s)\n",
              d.cat.objects.size(), d.build_s);
  return 0;
}
