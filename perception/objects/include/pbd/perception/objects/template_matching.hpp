#pragma once

// 3D template matching (Ogawara et al. §3.4, Table 3): robust 6-DOF
// alignment of an object template's surface to an object's depth region with
// an M-estimator weight, started at the attention point; the matching
// likelihood is the M-estimator-weighted mean distance (lower is better, as
// in Table 3) and the shape histogram is the vector of likelihoods over all
// templates. PCL stays in the source (pimpl).

#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pbd/api/objects.hpp"

namespace pbd::perception {

/// Robust weight function of the residuals.
enum class MEstimator { kHuber = 0, kTukey = 1, kLorentzian = 2 };

/// Settings of 3D template matching.
struct TemplateMatchOptions {
  MEstimator estimator = MEstimator::kTukey;
  double scale_m =
      0.015;            ///< M-estimator scale (Huber's k, Tukey's c, Lorentzian's sigma), m (> 0)
  int iterations = 30;  ///< most alignment iterations per start (>= 1)
  double spacing_m = 0.006;  ///< template surface sampling spacing, m (> 0)
  /// Starts at yaw 0, 2 pi / n, ...: the attention point fixes only the
  /// position (>= 1). A template symmetric under a turn of the starts (a
  /// cylinder, a square box) skips the starts that repeat an earlier one.
  int yaw_starts = 4;
  /// Correspondences from a precomputed grid around each template (cell
  /// size, m; 0: k-d tree queries only). Its cells within scale_m + half a
  /// cell's diagonal of the surface list the samples that can be nearest to
  /// a point in them, so a query there is exact; farther out a cell holds
  /// about its centre's nearest sample for the robust iterations, and an
  /// exact query (final steps, score) there or outside the grid (template
  /// bounds + 4 cm) asks the k-d tree. Building the grids of the
  /// catalogue's eight templates takes a few tenths of a second; matchers
  /// over the same templates and options share them.
  double grid_m = 0.004;
  /// The likelihood's template -> region term over about this many of the
  /// template's surface samples (every n-th; its visible ones count), >= 0;
  /// 0: all of them.
  int score_points = 600;
  /// Weight of a residual's part along the tangent plane of its nearest
  /// sample against its part along the sample's normal in the robust
  /// iterations, in [0, 1]: 0 point-to-plane, 1 point-to-point (Kabsch)
  /// steps, which slide along a flat face only a little per iteration;
  /// point-to-plane alone lets a view of one face slide off its edges.
  double tangent_weight = 0.2;
  /// After the robust iterations, this many point-to-point least-squares
  /// steps over the region points within scale_m of the template (weight
  /// 1, the rest 0; exact nearest samples), >= 0: the M-estimator also
  /// discounts noisy inliers, so the robust optimum is not the plain
  /// least-squares one of the RMSE.
  int final_steps = 2;
};

/// A template's surface samples in its object frame (z up, origin at the
/// centre of the face it stands on), with outward normals; inner faces
/// (inside another part) are left out.
struct TemplateSurface {
  std::string name;
  std::vector<Eigen::Vector3d> points;   ///< m
  std::vector<Eigen::Vector3d> normals;  ///< unit
};

/// Samples `t`'s surface every `spacing_m`. Throws PerceptionError
/// kBadOption for spacing_m <= 0 or a template with no part.
[[nodiscard]] TemplateSurface sample_template(const api::ObjectTemplate& t, double spacing_m);

/// The result of matching one template.
struct TemplateMatch {
  Eigen::Isometry3d table_from_object =
      Eigen::Isometry3d::Identity();  ///< estimated pose, table frame
  /// Matching likelihood: the mean of the M-estimator-weighted distances
  /// from the region's points to the template and from the template's
  /// visible points to the region, m (lower is better).
  double likelihood = 0;
  double rmse_m = 0;   ///< RMS distance of the region's points to the fitted template, m
  int iterations = 0;  ///< iterations of the best start
};

/// Matches templates against object regions.
class TemplateMatcher {
 public:
  /// Throws PerceptionError kBadOption for options out of range or no template.
  TemplateMatcher(const std::vector<api::ObjectTemplate>& templates,
                  TemplateMatchOptions options = {});
  ~TemplateMatcher();
  TemplateMatcher(TemplateMatcher&&) noexcept;
  TemplateMatcher& operator=(TemplateMatcher&&) noexcept;

  /// Whether the camera could have seen a point (table frame, m) at all.
  using Observable = std::function<bool(const Eigen::Vector3d&)>;

  /// Aligns template `index` to `region` (points of one object, table frame,
  /// m), started standing on the table at `start` (x, y of the attention
  /// point; z is ignored), seen from `camera` (table frame, m; decides which
  /// template points are visible). When `observable` is given, template
  /// points it rejects (outside the depth image, hidden behind something
  /// nearer) do not count against a pose in its likelihood either: a region
  /// cut short by an occluder or the stereo's blind columns is not taken
  /// for a smaller object. With `upright` the pose turns about the
  /// table's z only (4 DOF: yaw and position): an object standing on the
  /// table, whose roll and pitch a partial view (or a sphere's surface)
  /// cannot fix and whose turned origin would then move off its foot.
  /// Throws PerceptionError kEmptyCloud for fewer than 10 region points,
  /// kBadOption for a bad index.
  [[nodiscard]] TemplateMatch match(std::size_t index, const std::vector<Eigen::Vector3d>& region,
                                    const Eigen::Vector3d& start, const Eigen::Vector3d& camera,
                                    const Observable& observable = {}, bool upright = false) const;
  /// Shape histogram: likelihood of every template, in template order. Throws as match().
  [[nodiscard]] std::vector<double> shape_histogram(const std::vector<Eigen::Vector3d>& region,
                                                    const Eigen::Vector3d& start,
                                                    const Eigen::Vector3d& camera) const;
  /// Every template's match (pose and likelihood), in template order, over
  /// one k-d tree of `region`: the shape histogram together with the
  /// poses; `observable` as in match(). Throws as match().
  [[nodiscard]] std::vector<TemplateMatch> match_all(const std::vector<Eigen::Vector3d>& region,
                                                     const Eigen::Vector3d& start,
                                                     const Eigen::Vector3d& camera,
                                                     const Observable& observable = {}) const;
  /// As match_all() above, template k started from each of `starts[k]`
  /// (x, y on the table; one entry per template, each with at least one
  /// start), its best (lowest likelihood) start kept. Throws as match(), and
  /// PerceptionError kBadOption when `starts` does not have one non-empty
  /// list per template.
  [[nodiscard]] std::vector<TemplateMatch> match_all(
      const std::vector<Eigen::Vector3d>& region,
      const std::vector<std::vector<Eigen::Vector3d>>& starts, const Eigen::Vector3d& camera,
      const Observable& observable = {}) const;
  [[nodiscard]] const std::vector<TemplateSurface>& templates() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::perception
