// pbd-eval stereo: the depth pipeline, table segmentation and octomap on
// held-out rendered scenes against the renderer's ground truth.
// pbd-eval calibration: stereo calibration from real chessboard photographs.

#include "stereo_eval.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>

#include "pbd/api/error.hpp"
#include "pbd/perception/error/error.hpp"
#include "pbd/perception/scene/cloud.hpp"
#include "pbd/perception/scene/evaluation.hpp"
#include "pbd/perception/scene/table.hpp"
#include "pbd/perception/scene/table_map.hpp"
#include "pbd/perception/stereo/calibration.hpp"
#include "pbd/perception/stereo/depth.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::eval {

namespace {

namespace perception = pbd::perception;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

perception::Matcher matcher_of(const std::string& s) {
  if (s == "range-sgm") return perception::Matcher::kRangeSgm;
  if (s == "sgbm") return perception::Matcher::kSemiGlobal;
  if (s == "bm") return perception::Matcher::kBlock;
  if (s == "opencv-default") return perception::Matcher::kOpenCvDefault;
  throw api::InputError("--matcher", s, "must be range-sgm, sgbm, bm or opencv-default");
}

}  // namespace

int eval_stereo(const StereoEvalOptions& o) {
  const auto cat = api::load_object_catalog(api::default_object_catalog_path());
  const auto rig = sim::head_stereo_rig(o.width, o.height);
  const sim::StereoRenderer renderer(rig, cat);
  perception::DepthOptions dopt;
  dopt.matcher = matcher_of(o.matcher);
  if (dopt.matcher == perception::Matcher::kBlock) dopt.block_size = 9;
  perception::StereoDepth depth(rig, dopt);
  perception::DepthOptions base_opt;
  base_opt.matcher = perception::Matcher::kOpenCvDefault;
  perception::StereoDepth baseline(rig, base_opt);
  perception::TableOptions topt;
  if (o.table == "known") {
    topt.method = perception::TableMethod::kKnownGeometry;
  } else if (o.table != "ransac") {
    throw api::InputError("--table", o.table, "must be ransac or known");
  }
  const perception::TableSegmenter segmenter(topt);
  perception::TableMapOptions mopt;
  mopt.resolution_m = o.resolution_m;
  sim::SceneSamplerOptions sopt;
  if (!o.occluder) sopt.occluder_probability = 0;

  perception::DepthScore ours, base;
  struct Iou {
    double sum = 0;
    int n = 0, found = 0;
  };
  std::map<std::string, Iou> iou;
  perception::VoxelAgreement exact_sum, near_sum;
  double t_depth = 0, t_cloud = 0, t_table = 0, t_map = 0, t_base = 0;
  int frames = 0, errors = 0;
  for (int k = 0; k < o.scenes; ++k) {
    const std::uint64_t seed = o.first_seed + static_cast<std::uint64_t>(k);
    const sim::Scene scene = sim::sample_scene(cat, seed, sopt);
    const sim::StereoFrame f = renderer.render(scene, seed);
    try {
      auto t0 = Clock::now();
      const perception::DepthFrame d = depth.compute(f.left, f.right);
      t_depth += ms_since(t0);
      t0 = Clock::now();
      const perception::DepthFrame db = baseline.compute(f.left, f.right);
      t_base += ms_since(t0);
      ours += perception::score_depth(d, f.depth, rig, dopt.min_range_m, dopt.max_range_m);
      base += perception::score_depth(db, f.depth, rig, dopt.min_range_m, dopt.max_range_m);
      t0 = Clock::now();
      perception::PointCloud cloud;
      perception::depth_to_cloud(d.depth, f.left, rig, cloud, dopt.max_range_m);
      t_cloud += ms_since(t0);
      t0 = Clock::now();
      const perception::TableScene ts = segmenter.segment(cloud);
      t_table += ms_since(t0);
      // Segmentation: each object seen by at least 150 in-range pixels against the best region.
      for (std::size_t i = 0; i < scene.objects.size(); ++i) {
        const auto id = static_cast<std::uint16_t>(sim::kFirstObjectId + i);
        api::ImageGray8 truth = perception::label_mask(f.ids, id);
        std::size_t px = 0;
        for (std::size_t p = 0; p < truth.data.size(); ++p) {
          if (!(f.depth.data[p] >= dopt.min_range_m && f.depth.data[p] <= dopt.max_range_m))
            truth.data[p] = 0;
          px += truth.data[p] != 0 ? 1 : 0;
        }
        if (px < 150) continue;
        double best = 0;
        for (const auto& r : ts.objects) best = std::max(best, perception::mask_iou(r.mask, truth));
        auto& e = iou[cat.objects[scene.objects[i].model].name];
        e.sum += best;
        ++e.n;
        e.found += best >= 0.5 ? 1 : 0;
      }
      // Octomap of the estimated depth against the octomap of the true depth (same range), one
      // frame each.
      t0 = Clock::now();
      perception::TableMap map(mopt);
      map.insert(cloud);
      t_map += ms_since(t0);
      api::DepthImage truth_depth = f.depth;
      for (auto& z : truth_depth.data) {
        if (z > dopt.max_range_m) z = std::numeric_limits<float>::infinity();
        if (!(z >= dopt.min_range_m)) z = std::numeric_limits<float>::quiet_NaN();
      }
      perception::PointCloud truth_cloud;
      perception::depth_to_cloud(truth_depth, f.left, rig, truth_cloud, dopt.max_range_m);
      perception::TableMap truth_map(mopt);
      truth_map.insert(truth_cloud);
      const auto est = map.occupied_voxels(), gt = truth_map.occupied_voxels();
      const auto a0 = perception::compare_voxels(est, gt, 0),
                 a1 = perception::compare_voxels(est, gt, 1);
      for (auto [sum, a] : {std::pair{&exact_sum, &a0}, std::pair{&near_sum, &a1}}) {
        sum->estimated += a->estimated;
        sum->truth += a->truth;
        sum->matched += a->matched;
        sum->recalled += a->recalled;
      }
      ++frames;
    } catch (const perception::PerceptionError& e) {
      ++errors;
      std::fprintf(stderr, "scene %llu: %s (%s)\n", static_cast<unsigned long long>(seed), e.what(),
                   std::string(perception::to_string(e.code())).c_str());
    }
  }
  std::printf(
      "stereo on %d held-out rendered scenes (seeds %llu-%llu), %dx%d, baseline %.0f mm, range "
      "%.0f-%.0f mm, "
      "matcher %s, table %s; %d frames failed\n\n",
      o.scenes, static_cast<unsigned long long>(o.first_seed),
      static_cast<unsigned long long>(o.first_seed + o.scenes - 1), o.width, o.height,
      1000 * rig.baseline_m(), 1000 * dopt.min_range_m, 1000 * dopt.max_range_m, o.matcher.c_str(),
      o.table.c_str(), errors);
  std::printf("depth (pixels whose true depth is in range)      %12s %16s\n", "pipeline",
              "OpenCV default");
  std::printf("  bad pixels, disparity error > 2 px            %11.2f%% %15.2f%%\n",
              100 * ours.bad_rate(), 100 * base.bad_rate());
  std::printf("  bad pixels counting missing ones as bad       %11.2f%% %15.2f%%\n",
              100 * ours.bad_rate_all(), 100 * base.bad_rate_all());
  std::printf("  mean absolute depth error                     %9.2f mm %13.2f mm\n",
              ours.mean_abs_error_mm(), base.mean_abs_error_mm());
  std::printf("  density (pixels with a depth)                 %11.1f%% %15.1f%%\n",
              100 * ours.density(), 100 * base.density());
  std::printf("  depths where the truth is out of range        %11.2f%% %15.2f%%\n\n",
              ours.truth_pixels ? 100.0 * double(ours.spurious) / double(ours.truth_pixels) : 0.0,
              base.truth_pixels ? 100.0 * double(base.spurious) / double(base.truth_pixels) : 0.0);
  std::printf("segmentation: IoU of each object's best region with its true in-range mask\n");
  std::printf("  %-10s %8s %8s %14s\n", "object", "views", "mean IoU", "found (>= 0.5)");
  double all_sum = 0;
  int all_n = 0, all_found = 0;
  for (const auto& [name, e] : iou) {
    std::printf("  %-10s %8d %8.3f %13.0f%%\n", name.c_str(), e.n, e.n ? e.sum / e.n : 0.0,
                e.n ? 100.0 * e.found / e.n : 0.0);
    all_sum += e.sum;
    all_n += e.n;
    all_found += e.found;
  }
  std::printf("  %-10s %8d %8.3f %13.0f%%\n\n", "all", all_n, all_n ? all_sum / all_n : 0.0,
              all_n ? 100.0 * all_found / all_n : 0.0);
  std::printf(
      "octomap at %.0f mm: occupied voxels of one frame's map against the map of the true depth\n",
      1000 * o.resolution_m);
  std::printf(
      "  exact voxel:       %.1f%% of ours are true, %.1f%% of the true ones are ours (%zu vs %zu "
      "voxels)\n",
      100 * exact_sum.precision(), 100 * exact_sum.recall(), exact_sum.estimated, exact_sum.truth);
  std::printf("  within one voxel:  %.1f%% of ours are true, %.1f%% of the true ones are ours\n\n",
              100 * near_sum.precision(), 100 * near_sum.recall());
  const double n = frames > 0 ? frames : 1;
  std::printf(
      "time per frame (ms, this machine, as measured here): depth %.2f (OpenCV default SGBM %.2f), "
      "cloud %.2f, "
      "table and objects %.2f, octomap %.2f\n",
      t_depth / n, t_base / n, t_cloud / n, t_table / n, t_map / n);
  return errors == o.scenes ? 1 : 0;
}

int eval_calibration(const std::string& dir, const std::string& out) {
  std::vector<std::pair<api::Image<std::uint8_t>, api::Image<std::uint8_t>>> pairs;
  for (int i = 1; i <= 99; ++i) {
    char l[32], r[32];
    std::snprintf(l, sizeof l, "/left%02d.jpg", i);
    std::snprintf(r, sizeof r, "/right%02d.jpg", i);
    if (!std::filesystem::exists(dir + l) || !std::filesystem::exists(dir + r)) continue;
    pairs.emplace_back(perception::read_image(dir + l, true),
                       perception::read_image(dir + r, true));
  }
  if (pairs.empty()) throw api::InputError("--dir", dir, "no leftNN.jpg/rightNN.jpg pairs there");
  const perception::ChessboardSpec board{9, 6, 0.025};
  const auto c = perception::calibrate_stereo(pairs, board);
  const perception::Rectifier rect(c);
  double dy = 0;
  int n = 0;
  for (const auto& [l, r] : pairs) {
    const auto cl = perception::find_chessboard(l, board),
               cr = perception::find_chessboard(r, board);
    if (!cl || !cr) continue;
    for (std::size_t i = 0; i < cl->size(); ++i) {
      dy += std::abs(rect.rectify_left_point((*cl)[i].cast<double>()).y() -
                     rect.rectify_right_point((*cr)[i].cast<double>()).y());
      ++n;
    }
  }
  std::printf("stereo calibration from %s: %zu pairs, board found in both images of %d, %dx%d\n",
              dir.c_str(), pairs.size(), c.pairs_used, c.width, c.height);
  std::printf("  stereo reprojection error (RMS): %.3f px\n", c.rms_px);
  std::printf("  focal lengths: left %.1f / %.1f px, right %.1f / %.1f px\n", c.K1(0, 0),
              c.K1(1, 1), c.K2(0, 0), c.K2(1, 1));
  std::printf("  baseline: %.1f mm with 25 mm squares (T = %.1f, %.1f, %.1f mm)\n",
              1000 * c.T.norm(), 1000 * c.T.x(), 1000 * c.T.y(), 1000 * c.T.z());
  std::printf(
      "  after rectification, corners of the same board point differ by %.3f px in row on "
      "average\n",
      n ? dy / n : NAN);
  if (!out.empty()) {
    perception::save_calibration(c, out);
    std::printf("  written to %s\n", out.c_str());
  }
  return 0;
}

}  // namespace pbd::eval
