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

namespace {

perception::DepthOptions depth_options(const StereoEvalOptions& o) {
  perception::DepthOptions dopt;
  dopt.matcher = matcher_of(o.matcher);
  if (dopt.matcher == perception::Matcher::kBlock) dopt.block_size = 9;
  return dopt;
}

perception::DepthOptions baseline_options() {
  perception::DepthOptions base_opt;
  base_opt.matcher = perception::Matcher::kOpenCvDefault;
  return base_opt;
}

perception::TableOptions table_options(const StereoEvalOptions& o) {
  perception::TableOptions topt;
  if (o.table == "known") {
    topt.method = perception::TableMethod::kKnownGeometry;
  } else if (o.table != "ransac") {
    throw api::InputError("--table", o.table, "must be ransac or known");
  }
  return topt;
}

struct Iou {
  double sum = 0;
  int n = 0, found = 0;
};

/// The held-out scenes through the pipeline: what each scene adds to the
/// figures, and the figures.
class StereoEvaluation {
 public:
  // Members in the order the options are checked (--matcher, then --table).
  explicit StereoEvaluation(const StereoEvalOptions& o)
      : o_(o),
        cat_(api::load_object_catalog(api::default_object_catalog_path())),
        rig_(sim::head_stereo_rig(o.width, o.height)),
        renderer_(rig_, cat_),
        dopt_(depth_options(o)),
        depth_(rig_, dopt_),
        baseline_(rig_, baseline_options()),
        segmenter_(table_options(o)) {
    mopt_.resolution_m = o.resolution_m;
    if (!o.occluder) sopt_.occluder_probability = 0;
  }

  /// Renders scene `seed` and adds its figures; a frame perception fails
  /// on is counted and told on stderr.
  void add_scene(std::uint64_t seed);
  void print() const;
  [[nodiscard]] int errors() const { return errors_; }

 private:
  void add_frame(const sim::Scene& scene, const sim::StereoFrame& f);
  void add_segmentation(const sim::Scene& scene, const sim::StereoFrame& f,
                        const perception::TableScene& ts);
  void add_octomap(const sim::StereoFrame& f, const perception::PointCloud& cloud);
  void print_segmentation() const;

  const StereoEvalOptions& o_;
  const api::ObjectCatalog cat_;
  const api::StereoRig rig_;
  const sim::StereoRenderer renderer_;
  const perception::DepthOptions dopt_;
  perception::StereoDepth depth_;
  perception::StereoDepth baseline_;
  const perception::TableSegmenter segmenter_;
  perception::TableMapOptions mopt_;
  sim::SceneSamplerOptions sopt_;

  perception::DepthScore ours_, base_;
  std::map<std::string, Iou> iou_;
  perception::VoxelAgreement exact_sum_, near_sum_;
  double t_depth_ = 0, t_cloud_ = 0, t_table_ = 0, t_map_ = 0, t_base_ = 0;
  int frames_ = 0, errors_ = 0;
};

void StereoEvaluation::add_scene(std::uint64_t seed) {
  const sim::Scene scene = sim::sample_scene(cat_, seed, sopt_);
  const sim::StereoFrame f = renderer_.render(scene, seed);
  try {
    add_frame(scene, f);
    ++frames_;
  } catch (const perception::PerceptionError& e) {
    ++errors_;
    std::fprintf(stderr, "scene %llu: %s (%s)\n", static_cast<unsigned long long>(seed), e.what(),
                 std::string(perception::to_string(e.code())).c_str());
  }
}

void StereoEvaluation::add_frame(const sim::Scene& scene, const sim::StereoFrame& f) {
  auto t0 = Clock::now();
  const perception::DepthFrame d = depth_.compute(f.left, f.right);
  t_depth_ += ms_since(t0);
  t0 = Clock::now();
  const perception::DepthFrame db = baseline_.compute(f.left, f.right);
  t_base_ += ms_since(t0);
  ours_ += perception::score_depth(d, f.depth, rig_, dopt_.min_range_m, dopt_.max_range_m);
  base_ += perception::score_depth(db, f.depth, rig_, dopt_.min_range_m, dopt_.max_range_m);
  t0 = Clock::now();
  perception::PointCloud cloud;
  perception::depth_to_cloud(d.depth, f.left, rig_, cloud, dopt_.max_range_m);
  t_cloud_ += ms_since(t0);
  t0 = Clock::now();
  const perception::TableScene ts = segmenter_.segment(cloud);
  t_table_ += ms_since(t0);
  add_segmentation(scene, f, ts);
  add_octomap(f, cloud);
}

// Segmentation: each object seen by at least 150 in-range pixels against the best region.
void StereoEvaluation::add_segmentation(const sim::Scene& scene, const sim::StereoFrame& f,
                                        const perception::TableScene& ts) {
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const auto id = static_cast<std::uint16_t>(sim::kFirstObjectId + i);
    api::ImageGray8 truth = perception::label_mask(f.ids, id);
    std::size_t px = 0;
    for (std::size_t p = 0; p < truth.data.size(); ++p) {
      if (!(f.depth.data[p] >= dopt_.min_range_m && f.depth.data[p] <= dopt_.max_range_m))
        truth.data[p] = 0;
      px += truth.data[p] != 0 ? 1 : 0;
    }
    if (px < 150) continue;
    double best = 0;
    for (const auto& r : ts.objects) best = std::max(best, perception::mask_iou(r.mask, truth));
    auto& e = iou_[cat_.objects[scene.objects[i].model].name];
    e.sum += best;
    ++e.n;
    e.found += best >= 0.5 ? 1 : 0;
  }
}

// Octomap of the estimated depth against the octomap of the true depth (same range), one
// frame each.
void StereoEvaluation::add_octomap(const sim::StereoFrame& f, const perception::PointCloud& cloud) {
  const auto t0 = Clock::now();
  perception::TableMap map(mopt_);
  map.insert(cloud);
  t_map_ += ms_since(t0);
  api::DepthImage truth_depth = f.depth;
  for (auto& z : truth_depth.data) {
    if (z > dopt_.max_range_m) z = std::numeric_limits<float>::infinity();
    if (!(z >= dopt_.min_range_m)) z = std::numeric_limits<float>::quiet_NaN();
  }
  perception::PointCloud truth_cloud;
  perception::depth_to_cloud(truth_depth, f.left, rig_, truth_cloud, dopt_.max_range_m);
  perception::TableMap truth_map(mopt_);
  truth_map.insert(truth_cloud);
  const auto est = map.occupied_voxels(), gt = truth_map.occupied_voxels();
  const auto a0 = perception::compare_voxels(est, gt, 0),
             a1 = perception::compare_voxels(est, gt, 1);
  for (auto [sum, a] : {std::pair{&exact_sum_, &a0}, std::pair{&near_sum_, &a1}}) {
    sum->estimated += a->estimated;
    sum->truth += a->truth;
    sum->matched += a->matched;
    sum->recalled += a->recalled;
  }
}

void StereoEvaluation::print_segmentation() const {
  std::printf("segmentation: IoU of each object's best region with its true in-range mask\n");
  std::printf("  %-10s %8s %8s %14s\n", "object", "views", "mean IoU", "found (>= 0.5)");
  double all_sum = 0;
  int all_n = 0, all_found = 0;
  for (const auto& [name, e] : iou_) {
    std::printf("  %-10s %8d %8.3f %13.0f%%\n", name.c_str(), e.n, e.n ? e.sum / e.n : 0.0,
                e.n ? 100.0 * e.found / e.n : 0.0);
    all_sum += e.sum;
    all_n += e.n;
    all_found += e.found;
  }
  std::printf("  %-10s %8d %8.3f %13.0f%%\n\n", "all", all_n, all_n ? all_sum / all_n : 0.0,
              all_n ? 100.0 * all_found / all_n : 0.0);
}

void StereoEvaluation::print() const {
  const auto& o = o_;
  const auto& ours = ours_;
  const auto& base = base_;
  std::printf(
      "stereo on %d held-out rendered scenes (seeds %llu-%llu), %dx%d, baseline %.0f mm, range "
      "%.0f-%.0f mm, "
      "matcher %s, table %s; %d frames failed\n\n",
      o.scenes, static_cast<unsigned long long>(o.first_seed),
      static_cast<unsigned long long>(o.first_seed + o.scenes - 1), o.width, o.height,
      1000 * rig_.baseline_m(), 1000 * dopt_.min_range_m, 1000 * dopt_.max_range_m,
      o.matcher.c_str(), o.table.c_str(), errors_);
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
  print_segmentation();
  std::printf(
      "octomap at %.0f mm: occupied voxels of one frame's map against the map of the true depth\n",
      1000 * o.resolution_m);
  std::printf(
      "  exact voxel:       %.1f%% of ours are true, %.1f%% of the true ones are ours (%zu vs %zu "
      "voxels)\n",
      100 * exact_sum_.precision(), 100 * exact_sum_.recall(), exact_sum_.estimated,
      exact_sum_.truth);
  std::printf("  within one voxel:  %.1f%% of ours are true, %.1f%% of the true ones are ours\n\n",
              100 * near_sum_.precision(), 100 * near_sum_.recall());
  const double n = frames_ > 0 ? frames_ : 1;
  std::printf(
      "time per frame (ms, this machine, as measured here): depth %.2f (OpenCV default SGBM %.2f), "
      "cloud %.2f, "
      "table and objects %.2f, octomap %.2f\n",
      t_depth_ / n, t_base_ / n, t_cloud_ / n, t_table_ / n, t_map_ / n);
}

}  // namespace

int eval_stereo(const StereoEvalOptions& o) {
  StereoEvaluation evaluation(o);
  for (int k = 0; k < o.scenes; ++k)
    evaluation.add_scene(o.first_seed + static_cast<std::uint64_t>(k));
  evaluation.print();
  return evaluation.errors() == o.scenes ? 1 : 0;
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
