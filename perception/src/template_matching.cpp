#include "pbd/perception/template_matching.hpp"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "pbd/perception/error.hpp"

namespace pbd::perception {
namespace {

constexpr double kPi = 3.14159265358979323846;

pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const std::vector<Eigen::Vector3d>& pts) {
  auto c = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  c->reserve(pts.size());
  for (const auto& p : pts) c->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
  return c;
}

double weight(MEstimator e, double r, double s) {
  switch (e) {
    case MEstimator::kHuber: return r <= s ? 1.0 : s / r;
    case MEstimator::kTukey: {
      if (r >= s) return 0.0;
      const double u = r / s;
      return (1 - u * u) * (1 - u * u);
    }
    case MEstimator::kLorentzian: return 1.0 / (1.0 + 0.5 * (r / s) * (r / s));
  }
  return 1.0;
}

// Weighted rigid fit: T minimising sum w |T a_i - b_i|^2.
Eigen::Isometry3d kabsch(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b, const std::vector<double>& w) {
  double ws = 0;
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) ws += w[i], ca += w[i] * a[i], cb += w[i] * b[i];
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  if (ws <= 1e-12) return t;
  ca /= ws;
  cb /= ws;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) h += w[i] * (a[i] - ca) * (b[i] - cb).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  t.linear() = svd.matrixV() * d * svd.matrixU().transpose();
  t.translation() = cb - t.linear() * ca;
  return t;
}

void add_disc(TemplateSurface& s, const Eigen::Isometry3d& pose, double radius, double z, double sign, double spacing) {
  for (double r = 0; r <= radius + 1e-12; r += spacing) {
    const int n = std::max(1, static_cast<int>(std::ceil(2 * kPi * r / spacing)));
    for (int k = 0; k < n; ++k) {
      const double a = 2 * kPi * k / n;
      s.points.push_back(pose * Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z));
      s.normals.push_back(pose.linear() * Eigen::Vector3d(0, 0, sign));
    }
  }
}

}  // namespace

TemplateSurface sample_template(const api::ObjectTemplate& t, double spacing) {
  if (!(spacing > 0)) throw PerceptionError(ErrorCode::kBadOption, "spacing_m", std::to_string(spacing), "must be > 0");
  if (t.parts.empty()) throw PerceptionError(ErrorCode::kBadOption, "template", t.name, "has no part");
  TemplateSurface all;
  all.name = t.name;
  for (const auto& part : t.parts) {
    const Eigen::Vector3d h = part.size / 2;
    switch (part.shape) {
      case api::Shape::kBox:
        for (int axis = 0; axis < 3; ++axis) {
          const int i = (axis + 1) % 3, j = (axis + 2) % 3;
          for (double sign : {-1.0, 1.0}) {
            for (double a = -h[i]; a <= h[i] + 1e-12; a += spacing) {
              for (double b = -h[j]; b <= h[j] + 1e-12; b += spacing) {
                Eigen::Vector3d p, n = Eigen::Vector3d::Zero();
                p[axis] = sign * h[axis], p[i] = a, p[j] = b;
                n[axis] = sign;
                all.points.push_back(part.pose * p);
                all.normals.push_back(part.pose.linear() * n);
              }
            }
          }
        }
        break;
      case api::Shape::kCylinder: {
        const double r = part.radius();
        const int n = std::max(6, static_cast<int>(std::ceil(2 * kPi * r / spacing)));
        for (double z = -h.z(); z <= h.z() + 1e-12; z += spacing) {
          for (int k = 0; k < n; ++k) {
            const double a = 2 * kPi * k / n;
            all.points.push_back(part.pose * Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z));
            all.normals.push_back(part.pose.linear() * Eigen::Vector3d(std::cos(a), std::sin(a), 0));
          }
        }
        add_disc(all, part.pose, r, h.z(), 1, spacing);
        add_disc(all, part.pose, r, -h.z(), -1, spacing);
        break;
      }
      case api::Shape::kSphere: {
        const double r = part.radius();
        const int n = std::max(20, static_cast<int>(4 * kPi * r * r / (spacing * spacing)));
        for (int k = 0; k < n; ++k) {  // Fibonacci sphere
          const double z = 1 - (2.0 * k + 1) / n, rho = std::sqrt(1 - z * z), a = k * kPi * (3 - std::sqrt(5.0));
          const Eigen::Vector3d u(rho * std::cos(a), rho * std::sin(a), z);
          all.points.push_back(part.pose * (r * u));
          all.normals.push_back(part.pose.linear() * u);
        }
        break;
      }
    }
  }
  TemplateSurface out;
  out.name = t.name;
  for (std::size_t k = 0; k < all.points.size(); ++k) {
    if (t.contains(all.points[k] + 1e-4 * all.normals[k])) continue;  // inside another part
    out.points.push_back(all.points[k]);
    out.normals.push_back(all.normals[k]);
  }
  return out;
}

// Nearest template point of each cell centre of a grid around the template.
struct NearestGrid {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double cell = 0;
  double margin = 0;  // around the template's bounds: a point outside is at least this far from its surface, m
  int nx = 0, ny = 0, nz = 0;
  std::vector<std::int32_t> nearest;
  // Index of the nearest template point to q, or -1 outside the grid.
  [[nodiscard]] int find(const Eigen::Vector3d& q) const {
    if (nearest.empty()) return -1;
    const Eigen::Vector3d g = (q - origin) / cell;
    const int x = static_cast<int>(std::floor(g.x())), y = static_cast<int>(std::floor(g.y())), z = static_cast<int>(std::floor(g.z()));
    if (x < 0 || y < 0 || z < 0 || x >= nx || y >= ny || z >= nz) return -1;
    return nearest[(static_cast<std::size_t>(z) * static_cast<std::size_t>(ny) + static_cast<std::size_t>(y)) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(x)];
  }
};

NearestGrid build_grid(const TemplateSurface& t, const pcl::KdTreeFLANN<pcl::PointXYZ>& tree, double cell) {
  NearestGrid g;
  if (cell <= 0) return g;
  Eigen::AlignedBox3d box;
  for (const auto& p : t.points) box.extend(p);
  g.margin = 0.04;
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(g.margin);
  g.origin = box.min() - margin;
  g.cell = cell;
  const Eigen::Vector3d size = box.sizes() + 2 * margin;
  g.nx = static_cast<int>(std::ceil(size.x() / cell));
  g.ny = static_cast<int>(std::ceil(size.y() / cell));
  g.nz = static_cast<int>(std::ceil(size.z() / cell));
  g.nearest.resize(static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny) * static_cast<std::size_t>(g.nz));
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  std::size_t k = 0;
  for (int z = 0; z < g.nz; ++z) {
    for (int y = 0; y < g.ny; ++y) {
      for (int x = 0; x < g.nx; ++x) {
        const Eigen::Vector3d c = g.origin + cell * Eigen::Vector3d(x + 0.5, y + 0.5, z + 0.5);
        tree.nearestKSearch(pcl::PointXYZ(static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z())), 1, idx, d2);
        g.nearest[k++] = idx[0];
      }
    }
  }
  return g;
}

// Number of distinct yaw starts of a template among `n` (2 pi k / n): a
// start that differs from an earlier one by a turn the template is
// symmetric under (a cylinder under any, a square box under a quarter, a
// box under a half turn) would repeat it. The least k whose turn maps every
// surface sample within `tolerance` of another one.
int distinct_yaw_starts(const TemplateSurface& t, const pcl::KdTreeFLANN<pcl::PointXYZ>& tree, int n, double tolerance) {
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  const auto t2 = static_cast<float>(tolerance * tolerance);
  for (int k = 1; k < n; ++k) {
    if (n % k != 0) continue;  // a symmetry of the starts' grid divides n
    const Eigen::Matrix3d turn = Eigen::AngleAxisd(2 * kPi * k / n, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    bool symmetric = true;
    for (std::size_t i = 0; i < t.points.size() && symmetric; ++i) {
      const Eigen::Vector3d q = turn * t.points[i];
      tree.nearestKSearch(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())), 1, idx, d2);
      symmetric = d2[0] <= t2;
    }
    if (symmetric) return k;
  }
  return n;
}

struct TemplateMatcher::Impl {
  TemplateMatchOptions options;
  std::vector<TemplateSurface> templates;
  std::vector<pcl::KdTreeFLANN<pcl::PointXYZ>> trees;
  std::vector<NearestGrid> grids;
  std::vector<int> yaw_starts;  // distinct yaw starts per template

  TemplateMatch match(std::size_t index, const std::vector<Eigen::Vector3d>& region, const pcl::KdTreeFLANN<pcl::PointXYZ>& region_tree,
                      const Eigen::Vector3d& start, const Eigen::Vector3d& camera, const Observable& observable) const {
    const auto& tpl = templates[index];
    const auto& tree = trees[index];
    const auto& grid = grids[index];
    const double cap = 3 * options.scale_m;
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    std::vector<Eigen::Vector3d> a(region.size()), b(region.size());
    std::vector<double> w(region.size());
    TemplateMatch best;
    best.likelihood = std::numeric_limits<double>::infinity();
    for (int s = 0; s < yaw_starts[index]; ++s) {
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.translation() = Eigen::Vector3d(start.x(), start.y(), 0);
      pose.linear() = Eigen::AngleAxisd(2 * kPi * s / options.yaw_starts, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      // Correspondences of the region's points at `pose` and their weights
      // at `scale`: the M-estimator's, or with `support` 1 within the scale
      // and 0 beyond it.
      auto correspond = [&](const Eigen::Isometry3d& at, double scale, bool support) {
        // (The final step's correspondences come from the k-d tree: the
        // grid's nearest point to a cell's centre is up to half a cell off.)
        const Eigen::Isometry3d inv = at.inverse();
        // Outside the grid a point is at least its margin from the surface:
        // past a scale no larger, weight 0 whichever template point is nearest.
        const bool zero_outside = (support || options.estimator == MEstimator::kTukey) && scale <= grid.margin;
        for (std::size_t i = 0; i < region.size(); ++i) {
          const Eigen::Vector3d q = inv * region[i];
          const int cell = grid.find(q);
          if (cell < 0 && zero_outside && !grid.nearest.empty()) {
            a[i] = b[i] = region[i];
            w[i] = 0;
            continue;
          }
          int n = support ? -1 : cell;
          if (n < 0) {
            tree.nearestKSearch(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())), 1, idx, d2);
            n = idx[0];
          }
          a[i] = tpl.points[static_cast<std::size_t>(n)];
          b[i] = region[i];
          const double r = (at * a[i] - b[i]).norm();
          w[i] = support ? (r < scale ? 1.0 : 0.0) : weight(options.estimator, r, scale);
        }
        return !w.empty() && *std::max_element(w.begin(), w.end()) > 0;
      };
      int it = 0;
      for (; it < options.iterations; ++it) {
        const double scale = options.scale_m * std::max(1.0, 4 * std::pow(0.8, it));  // wide first, then the set scale
        if (!correspond(pose, scale, false)) break;
        const Eigen::Isometry3d next = kabsch(a, b, w);
        const double moved = (next.translation() - pose.translation()).norm() + Eigen::AngleAxisd(next.linear() * pose.linear().transpose()).angle() * 0.05;
        pose = next;
        if (moved < 1e-5 && it > 5) break;
      }
      // One least-squares step on the M-estimator's support (residuals under
      // scale_m weighted 1, the rest 0): the robust weights also discount the
      // noisy inliers, so the robust optimum is not the least-squares one on
      // them; this moves the pose there (ICP's plain RMSE), outliers staying out.
      for (int k = 0; k < options.final_steps && correspond(pose, options.scale_m, true); ++k) pose = kabsch(a, b, w);
      // Score: region -> template and visible template -> region, distances capped at 3 scales.
      const Eigen::Isometry3d inv = pose.inverse();
      double sum_a = 0, sq = 0;
      for (const auto& p : region) {
        const Eigen::Vector3d q = inv * p;
        tree.nearestKSearch(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())), 1, idx, d2);
        const double r = (q - tpl.points[static_cast<std::size_t>(idx[0])]).norm();
        sum_a += std::min(r, cap);
        sq += r * r;
      }
      // Visible template -> region over an even subsample of the template
      // (the mean of a few hundred samples is as good; a plate has thousands).
      double sum_b = 0;
      std::size_t visible = 0;
      const std::size_t stride = options.score_points > 0 ? std::max<std::size_t>(1, tpl.points.size() / static_cast<std::size_t>(options.score_points)) : 1;
      for (std::size_t k = 0; k < tpl.points.size(); k += stride) {
        const Eigen::Vector3d p = pose * tpl.points[k];
        if (p.z() < 0.005 || (pose.linear() * tpl.normals[k]).dot(camera - p) <= 0 || (observable && !observable(p))) continue;
        region_tree.nearestKSearch(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())), 1, idx, d2);
        sum_b += std::min(std::sqrt(static_cast<double>(d2[0])), cap);
        ++visible;
      }
      const double lik = 0.5 * (sum_a / static_cast<double>(region.size()) + (visible ? sum_b / static_cast<double>(visible) : cap));
      if (lik < best.likelihood) {
        best.likelihood = lik;
        best.table_from_object = pose;
        best.rmse_m = std::sqrt(sq / static_cast<double>(region.size()));
        best.iterations = it;
      }
    }
    return best;
  }
};

TemplateMatcher::TemplateMatcher(const std::vector<api::ObjectTemplate>& templates, TemplateMatchOptions options)
    : impl_(std::make_unique<Impl>()) {
  if (templates.empty()) throw PerceptionError(ErrorCode::kBadOption, "templates", "0", "need at least one template");
  if (!(options.scale_m > 0)) throw PerceptionError(ErrorCode::kBadOption, "scale_m", std::to_string(options.scale_m), "must be > 0");
  if (options.iterations < 1) throw PerceptionError(ErrorCode::kBadOption, "iterations", std::to_string(options.iterations), "must be >= 1");
  if (!(options.grid_m >= 0)) throw PerceptionError(ErrorCode::kBadOption, "grid_m", std::to_string(options.grid_m), "must be >= 0");
  if (options.final_steps < 0) throw PerceptionError(ErrorCode::kBadOption, "final_steps", std::to_string(options.final_steps), "must be >= 0");
  if (options.score_points < 0) throw PerceptionError(ErrorCode::kBadOption, "score_points", std::to_string(options.score_points), "must be >= 0");
  if (options.yaw_starts < 1) throw PerceptionError(ErrorCode::kBadOption, "yaw_starts", std::to_string(options.yaw_starts), "must be >= 1");
  impl_->options = options;
  for (const auto& t : templates) {
    impl_->templates.push_back(sample_template(t, options.spacing_m));
    impl_->trees.emplace_back();
    impl_->trees.back().setInputCloud(to_pcl(impl_->templates.back().points));
    impl_->grids.push_back(build_grid(impl_->templates.back(), impl_->trees.back(), options.grid_m));
    impl_->yaw_starts.push_back(distinct_yaw_starts(impl_->templates.back(), impl_->trees.back(), options.yaw_starts, options.spacing_m));
  }
}

TemplateMatcher::~TemplateMatcher() = default;
TemplateMatcher::TemplateMatcher(TemplateMatcher&&) noexcept = default;
TemplateMatcher& TemplateMatcher::operator=(TemplateMatcher&&) noexcept = default;

const std::vector<TemplateSurface>& TemplateMatcher::templates() const noexcept { return impl_->templates; }

namespace {
void check_region(const std::vector<Eigen::Vector3d>& region) {
  if (region.size() < 10) throw PerceptionError(ErrorCode::kEmptyCloud, "region", std::to_string(region.size()) + " points", "need at least 10 points");
}
}  // namespace

TemplateMatch TemplateMatcher::match(std::size_t index, const std::vector<Eigen::Vector3d>& region, const Eigen::Vector3d& start,
                                     const Eigen::Vector3d& camera, const Observable& observable) const {
  check_region(region);
  if (index >= impl_->templates.size()) throw PerceptionError(ErrorCode::kBadOption, "index", std::to_string(index), "no such template");
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(to_pcl(region));
  return impl_->match(index, region, tree, start, camera, observable);
}

std::vector<double> TemplateMatcher::shape_histogram(const std::vector<Eigen::Vector3d>& region, const Eigen::Vector3d& start,
                                                     const Eigen::Vector3d& camera) const {
  std::vector<double> h;
  for (const auto& m : match_all(region, start, camera)) h.push_back(m.likelihood);
  return h;
}

}  // namespace pbd::perception

namespace pbd::perception {

std::vector<TemplateMatch> TemplateMatcher::match_all(const std::vector<Eigen::Vector3d>& region, const Eigen::Vector3d& start,
                                                      const Eigen::Vector3d& camera, const Observable& observable) const {
  check_region(region);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(to_pcl(region));
  std::vector<TemplateMatch> out;
  out.reserve(impl_->templates.size());
  for (std::size_t k = 0; k < impl_->templates.size(); ++k) out.push_back(impl_->match(k, region, tree, start, camera, observable));
  return out;
}

std::vector<TemplateMatch> TemplateMatcher::match_all(const std::vector<Eigen::Vector3d>& region,
                                                      const std::vector<std::vector<Eigen::Vector3d>>& starts, const Eigen::Vector3d& camera,
                                                      const Observable& observable) const {
  check_region(region);
  const bool one_each = starts.size() == impl_->templates.size() &&
                        std::none_of(starts.begin(), starts.end(), [](const std::vector<Eigen::Vector3d>& s) { return s.empty(); });
  if (!one_each) {
    throw PerceptionError(ErrorCode::kBadOption, "starts", std::to_string(starts.size()) + " lists",
                          "need one non-empty list per template (" + std::to_string(impl_->templates.size()) + ")");
  }
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(to_pcl(region));
  std::vector<TemplateMatch> out;
  out.reserve(impl_->templates.size());
  for (std::size_t k = 0; k < impl_->templates.size(); ++k) {
    for (const auto& start : starts[k]) {
      auto m = impl_->match(k, region, tree, start, camera, observable);
      if (out.size() == k) out.push_back(m);
      else if (m.likelihood < out[k].likelihood) out[k] = m;
    }
  }
  return out;
}

}  // namespace pbd::perception
