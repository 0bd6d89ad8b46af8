#include "pbd/perception/objects/template_matching.hpp"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <utility>

#include "pbd/perception/error/error.hpp"

namespace pbd::perception {
namespace {

constexpr double kPi = 3.14159265358979323846;

pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const std::vector<Eigen::Vector3d>& pts) {
  auto c = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  c->reserve(pts.size());
  for (const auto& p : pts)
    c->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                               static_cast<float>(p.z())));
  return c;
}

double weight(MEstimator e, double r, double s) {
  switch (e) {
    case MEstimator::kHuber:
      return r <= s ? 1.0 : s / r;
    case MEstimator::kTukey: {
      if (r >= s) return 0.0;
      const double u = r / s;
      return (1 - u * u) * (1 - u * u);
    }
    case MEstimator::kLorentzian:
      return 1.0 / (1.0 + 0.5 * (r / s) * (r / s));
  }
  return 1.0;
}

// Weighted rigid fit: T minimising sum w |T a_i - b_i|^2; `upright`: T
// turns about z only (the object frame's z stays the table's).
Eigen::Isometry3d kabsch(const std::vector<Eigen::Vector3d>& a,
                         const std::vector<Eigen::Vector3d>& b, const std::vector<double>& w,
                         bool upright) {
  double ws = 0;
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) ws += w[i], ca += w[i] * a[i], cb += w[i] * b[i];
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  if (ws <= 1e-12) return t;
  ca /= ws;
  cb /= ws;
  if (upright) {
    // The planar Procrustes turn of the points' x, y about their centroids.
    double c = 0, sn = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      const Eigen::Vector3d p = a[i] - ca, q = b[i] - cb;
      c += w[i] * (p.x() * q.x() + p.y() * q.y());
      sn += w[i] * (p.x() * q.y() - p.y() * q.x());
    }
    t.linear() = Eigen::AngleAxisd(std::atan2(sn, c), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    t.translation() = cb - t.linear() * ca;
    return t;
  }
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) h += w[i] * (a[i] - ca) * (b[i] - cb).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  t.linear() = svd.matrixV() * d * svd.matrixU().transpose();
  t.translation() = cb - t.linear() * ca;
  return t;
}

// Weighted step towards the samples' surface: the pose that moves the
// region's points `b` (table frame), seen from the template's frame at
// `pose`, onto their samples `a` (normals `n`, template frame), minimising
// sum w ((q - a) . n)^2 + tangent |(q - a) off n|^2, linearised in a small
// turn about the points' weighted centroid. With a small tangent weight a
// flat face pulls mostly along its normal, so the pose slides along it as
// far as the other faces and edges ask in a few steps instead of crawling
// as point-to-point steps do (tangent 1), while a view of one face alone
// still holds the pose near its samples. A turn or shift the surface cannot
// tell (a sphere's turns, a cylinder's yaw) is damped to none. `upright`:
// the turn is about the template's z alone (an upright pose stays upright).
Eigen::Isometry3d surface_step(const Eigen::Isometry3d& pose, const std::vector<Eigen::Vector3d>& a,
                               const std::vector<Eigen::Vector3d>& n,
                               const std::vector<Eigen::Vector3d>& b, const std::vector<double>& w,
                               double tangent, bool upright) {
  const Eigen::Isometry3d inv = pose.inverse();
  double ws = 0;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < b.size(); ++i) ws += w[i], c += w[i] * (inv * b[i]);
  if (ws <= 1e-12) return pose;
  c /= ws;
  // With v = q - c, J = d(q + omega x v + t) / d(omega, t) and
  // M = tangent I + (1 - tangent) n n^T: J^T M J = tangent J^T J + (1 -
  // tangent) u u^T with u = (v x n, n), J^T J = [|v|^2 I - v v^T, [v]x;
  // -[v]x, I], whose off-diagonal blocks sum to 0 about the centroid.
  Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix3d vv = Eigen::Matrix3d::Zero();
  double sum_v2 = 0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (w[i] <= 0) continue;
    const Eigen::Vector3d q = inv * b[i], v = q - c, e = q - a[i];
    Eigen::Matrix<double, 6, 1> u;
    u << v.cross(n[i]), n[i];
    h.noalias() += (w[i] * (1 - tangent)) * u * u.transpose();
    vv.noalias() += w[i] * v * v.transpose();
    sum_v2 += w[i] * v.squaredNorm();
    g.head<3>() += w[i] * (tangent * v.cross(e) + (1 - tangent) * e.dot(n[i]) * v.cross(n[i]));
    g.tail<3>() += w[i] * (tangent * e + (1 - tangent) * e.dot(n[i]) * n[i]);
  }
  h.topLeftCorner<3, 3>() += tangent * (sum_v2 * Eigen::Matrix3d::Identity() - vv);
  h.bottomRightCorner<3, 3>() += tangent * ws * Eigen::Matrix3d::Identity();
  // Damping far below a determined direction's curvature (per point: about
  // the object's size squared for turns, 1 for shifts).
  h.diagonal().array() += 1e-6 * ws;
  Eigen::Matrix<double, 6, 1> x = Eigen::Matrix<double, 6, 1>::Zero();
  if (upright) {
    x.tail<4>() = h.bottomRightCorner<4, 4>().ldlt().solve(-g.tail<4>());  // (omega_z, t)
  } else {
    x = h.ldlt().solve(-g);
  }
  const Eigen::Vector3d omega = x.head<3>();
  Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
  if (omega.norm() > 0)
    step.linear() = Eigen::AngleAxisd(omega.norm(), omega.normalized()).toRotationMatrix();
  step.translation() = c + x.tail<3>() - step.linear() * c;
  return (step * inv).inverse();
}

void add_disc(TemplateSurface& s, const Eigen::Isometry3d& pose, double radius, double z,
              double sign, double spacing) {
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
  if (!(spacing > 0))
    throw PerceptionError(ErrorCode::kBadOption, "spacing_m", std::to_string(spacing),
                          "must be > 0");
  if (t.parts.empty())
    throw PerceptionError(ErrorCode::kBadOption, "template", t.name, "has no part");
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
            all.normals.push_back(part.pose.linear() *
                                  Eigen::Vector3d(std::cos(a), std::sin(a), 0));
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
          const double z = 1 - (2.0 * k + 1) / n, rho = std::sqrt(1 - z * z),
                       a = k * kPi * (3 - std::sqrt(5.0));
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

// The template's surface samples nearest to points of a grid's cells, for
// correspondences without a k-d tree query (template frame). Cells within
// `band` of the surface (at their centre) list every sample that can be the
// nearest one to some point of the cell, so a query there is exact: a
// sample p can be nearest to a point q of the cell only if it is within
// d_c + 2 h of the cell's centre (d_c: the centre's nearest distance, h:
// half the cell's diagonal) and, for some q of the cell, no farther than
// the centre's nearest sample p0 (the half-space of points nearer p than
// p0 meets the cell). Beyond the band a cell keeps one sample propagated
// from its neighbours (about the centre's nearest; good enough while the
// alignment is still far off), and a point there is more than band - h
// from the surface.
struct SurfaceGrid {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double cell = 0;
  double margin = 0;  // around the template's bounds: a point outside the grid is at least this far
                      // from the surface, m
  double band = 0;    // cells whose centre is within this of the surface answer exactly, m
  int nx = 0, ny = 0, nz = 0;
  std::vector<std::int32_t>
      nearest;  // per cell: nearest sample to its centre (exact in the band), -1 none
  std::vector<std::uint32_t>
      first;  // per cell + 1: the band cell k's candidates are candidates[first[k], first[k + 1])
  std::vector<std::int32_t> candidates;

  // Cell of q, or -1 outside the grid.
  [[nodiscard]] std::ptrdiff_t cell_of(const Eigen::Vector3d& q) const {
    if (nearest.empty()) return -1;
    const Eigen::Vector3d g = (q - origin) / cell;
    const int x = static_cast<int>(std::floor(g.x())), y = static_cast<int>(std::floor(g.y())),
              z = static_cast<int>(std::floor(g.z()));
    if (x < 0 || y < 0 || z < 0 || x >= nx || y >= ny || z >= nz) return -1;
    return (static_cast<std::ptrdiff_t>(z) * ny + y) * nx + x;
  }
  [[nodiscard]] bool exact(std::ptrdiff_t k) const {
    return k >= 0 && first[static_cast<std::size_t>(k) + 1] > first[static_cast<std::size_t>(k)];
  }
  // Exact nearest of `points` to q in band cell k: its index and squared distance.
  [[nodiscard]] std::pair<int, double> nearest_in(
      std::ptrdiff_t k, const Eigen::Vector3d& q,
      const std::vector<Eigen::Vector3d>& points) const {
    int best = -1;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (auto c = first[static_cast<std::size_t>(k)], e = first[static_cast<std::size_t>(k) + 1];
         c < e; ++c) {
      const double d2 = (points[static_cast<std::size_t>(candidates[c])] - q).squaredNorm();
      if (d2 < best_d2) best_d2 = d2, best = candidates[c];
    }
    return {best, best_d2};
  }
};

SurfaceGrid build_grid(const TemplateSurface& t, double cell, double band) {
  SurfaceGrid g;
  if (cell <= 0) return g;
  Eigen::AlignedBox3d box;
  for (const auto& p : t.points) box.extend(p);
  g.margin = 0.04;
  g.band = band;
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(g.margin);
  g.origin = box.min() - margin;
  g.cell = cell;
  const Eigen::Vector3d size = box.sizes() + 2 * margin;
  g.nx = static_cast<int>(std::ceil(size.x() / cell));
  g.ny = static_cast<int>(std::ceil(size.y() / cell));
  g.nz = static_cast<int>(std::ceil(size.z() / cell));
  const std::size_t n = static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny) *
                        static_cast<std::size_t>(g.nz);
  g.nearest.assign(n, -1);
  std::vector<double> d2(n, std::numeric_limits<double>::infinity());
  auto centre = [&](int x, int y, int z) {
    return Eigen::Vector3d(g.origin + cell * Eigen::Vector3d(x + 0.5, y + 0.5, z + 0.5));
  };
  auto index = [&](int x, int y, int z) {
    return (static_cast<std::size_t>(z) * static_cast<std::size_t>(g.ny) +
            static_cast<std::size_t>(y)) *
               static_cast<std::size_t>(g.nx) +
           static_cast<std::size_t>(x);
  };
  // Calls f(cell index, centre) for the cells whose centre is within r of
  // p, each row of the ball's cells from its ends.
  auto near_cells = [&](const Eigen::Vector3d& p, double r, auto&& f) {
    const Eigen::Vector3d g0 =
        (p - g.origin) / cell - Eigen::Vector3d::Constant(0.5);  // p in cell-centre coordinates
    const double rc = r / cell;
    const int z0 = std::max(0, static_cast<int>(std::ceil(g0.z() - rc))),
              z1 = std::min(g.nz - 1, static_cast<int>(std::floor(g0.z() + rc)));
    for (int z = z0; z <= z1; ++z) {
      const double rz = rc * rc - (z - g0.z()) * (z - g0.z());
      if (rz < 0) continue;
      const double sy = std::sqrt(rz);
      const int y0 = std::max(0, static_cast<int>(std::ceil(g0.y() - sy))),
                y1 = std::min(g.ny - 1, static_cast<int>(std::floor(g0.y() + sy)));
      for (int y = y0; y <= y1; ++y) {
        const double ry = rz - (y - g0.y()) * (y - g0.y());
        if (ry < 0) continue;
        const double sx = std::sqrt(ry);
        const int x0 = std::max(0, static_cast<int>(std::ceil(g0.x() - sx))),
                  x1 = std::min(g.nx - 1, static_cast<int>(std::floor(g0.x() + sx)));
        std::size_t k = index(x0, y, z);
        for (int x = x0; x <= x1; ++x, ++k) f(k, centre(x, y, z));
      }
    }
  };
  // Exact nearest sample of every centre within the band: each sample
  // offers itself to the cells within the band of it.
  for (std::size_t j = 0; j < t.points.size(); ++j) {
    near_cells(t.points[j], band, [&](std::size_t k, const Eigen::Vector3d& c) {
      const double e = (c - t.points[j]).squaredNorm();
      if (e < d2[k]) d2[k] = e, g.nearest[k] = static_cast<std::int32_t>(j);
    });
  }
  // Beyond the band: each cell takes the best of its neighbours' samples,
  // one raster pass forward (the 13 neighbours before it) and one back.
  const std::vector<std::uint8_t> in_band = [&] {
    std::vector<std::uint8_t> b(n);
    for (std::size_t k = 0; k < n; ++k) b[k] = g.nearest[k] >= 0 ? 1 : 0;
    return b;
  }();
  for (int pass = 0; pass < 2; ++pass) {
    const int step = pass == 0 ? 1 : -1;
    for (int z = pass == 0 ? 0 : g.nz - 1; z >= 0 && z < g.nz; z += step) {
      for (int y = pass == 0 ? 0 : g.ny - 1; y >= 0 && y < g.ny; y += step) {
        for (int x = pass == 0 ? 0 : g.nx - 1; x >= 0 && x < g.nx; x += step) {
          const std::size_t k = index(x, y, z);
          if (in_band[k] != 0) continue;
          const Eigen::Vector3d c = centre(x, y, z);
          for (int dz = -1; dz <= 0; ++dz) {
            for (int dy = -1; dy <= 1; ++dy) {
              for (int dx = -1; dx <= 1; ++dx) {
                if (dz == 0 && (dy > 0 || (dy == 0 && dx >= 0)))
                  continue;  // only the cells already visited
                const int ax = x + step * dx, ay = y + step * dy, az = z + step * dz;
                if (ax < 0 || ay < 0 || az < 0 || ax >= g.nx || ay >= g.ny || az >= g.nz) continue;
                const std::int32_t s = g.nearest[index(ax, ay, az)];
                if (s < 0 || s == g.nearest[k]) continue;
                const double e = (c - t.points[static_cast<std::size_t>(s)]).squaredNorm();
                if (e < d2[k]) d2[k] = e, g.nearest[k] = s;
              }
            }
          }
        }
      }
    }
  }
  // The band cells' candidates: each sample offers itself to the band
  // cells within d_c + 2 h of it (pairs sorted by cell, counting).
  const double h = cell * std::sqrt(3.0) / 2;
  std::vector<double> reach2(n, -1);  // (d_c + 2 h)^2 of a band cell, -1 elsewhere
  for (std::size_t k = 0; k < n; ++k) {
    if (in_band[k] != 0) reach2[k] = (std::sqrt(d2[k]) + 2 * h) * (std::sqrt(d2[k]) + 2 * h);
  }
  std::vector<std::pair<std::uint32_t, std::int32_t>> pairs;
  for (std::size_t j = 0; j < t.points.size(); ++j) {
    const Eigen::Vector3d& p = t.points[j];
    const double pp = p.squaredNorm();
    near_cells(p, band + 2 * h, [&](std::size_t k, const Eigen::Vector3d& c) {
      if ((c - p).squaredNorm() > reach2[k]) return;
      // p is no nearer than p0 to any point of the cell: never the nearest there.
      const Eigen::Vector3d& p0 = t.points[static_cast<std::size_t>(g.nearest[k])];
      const Eigen::Vector3d v = p0 - p;
      if (2 * (c.dot(v) - 0.5 * cell * v.cwiseAbs().sum()) + pp - p0.squaredNorm() > 1e-12) return;
      pairs.emplace_back(static_cast<std::uint32_t>(k), static_cast<std::int32_t>(j));
    });
  }
  g.first.assign(n + 1, 0);
  for (const auto& [k, j] : pairs) ++g.first[k + 1];
  for (std::size_t k = 0; k < n; ++k) g.first[k + 1] += g.first[k];
  g.candidates.resize(pairs.size());
  {
    std::vector<std::uint32_t> fill(g.first.begin(), g.first.end() - 1);
    for (const auto& [k, j] : pairs) g.candidates[fill[k]++] = j;
  }
  return g;
}

// A grid is a function of a template's samples, the cell and the band
// alone, and takes a while to build: the matchers of one process share it
// while any of them holds it (the perception service trains its library
// with one matcher, analyses attention points with another and tracks the
// scene with a third, all over the same catalogue).
std::shared_ptr<const SurfaceGrid> shared_grid(const TemplateSurface& t, double cell, double band) {
  struct Entry {
    std::vector<Eigen::Vector3d> points;
    double cell, band;
    std::weak_ptr<const SurfaceGrid> grid;
  };
  static std::mutex mutex;
  static std::vector<Entry> cache;
  const std::lock_guard lock(mutex);
  cache.erase(
      std::remove_if(cache.begin(), cache.end(), [](const Entry& e) { return e.grid.expired(); }),
      cache.end());
  for (const auto& e : cache) {
    if (e.cell != cell || e.band != band || e.points != t.points) continue;
    if (auto g = e.grid.lock()) return g;
  }
  auto g = std::make_shared<const SurfaceGrid>(build_grid(t, cell, band));
  cache.push_back({t.points, cell, band, g});
  return g;
}

// Number of distinct yaw starts of a template among `n` (2 pi k / n): a
// start that differs from an earlier one by a turn the template is
// symmetric under (a cylinder under any, a square box under a quarter, a
// box under a half turn) would repeat it. The least k whose turn maps every
// surface sample within `tolerance` of another one.
int distinct_yaw_starts(const TemplateSurface& t, const pcl::KdTreeFLANN<pcl::PointXYZ>& tree,
                        int n, double tolerance) {
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  const auto t2 = static_cast<float>(tolerance * tolerance);
  for (int k = 1; k < n; ++k) {
    if (n % k != 0) continue;  // a symmetry of the starts' grid divides n
    const Eigen::Matrix3d turn =
        Eigen::AngleAxisd(2 * kPi * k / n, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    bool symmetric = true;
    for (std::size_t i = 0; i < t.points.size() && symmetric; ++i) {
      const Eigen::Vector3d q = turn * t.points[i];
      tree.nearestKSearch(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()),
                                        static_cast<float>(q.z())),
                          1, idx, d2);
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
  std::vector<std::shared_ptr<const SurfaceGrid>> grids;
  std::vector<int> yaw_starts;  // distinct yaw starts per template

  // Nearest sample of template `index` to q (template frame): its index
  // and distance, m. Exact; from the grid in its band, else the k-d tree.
  std::pair<int, double> nearest(std::size_t index, const Eigen::Vector3d& q, std::ptrdiff_t cell,
                                 std::vector<int>& idx, std::vector<float>& d2) const {
    const auto& grid = *grids[index];
    if (grid.exact(cell)) {
      const auto [n, e] = grid.nearest_in(cell, q, templates[index].points);
      return {n, std::sqrt(e)};
    }
    trees[index].nearestKSearch(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()),
                                              static_cast<float>(q.z())),
                                1, idx, d2);
    return {idx[0], (q - templates[index].points[static_cast<std::size_t>(idx[0])]).norm()};
  }

  TemplateMatch match(std::size_t index, const std::vector<Eigen::Vector3d>& region,
                      const pcl::KdTreeFLANN<pcl::PointXYZ>& region_tree,
                      const Eigen::Vector3d& start, const Eigen::Vector3d& camera,
                      const Observable& observable, bool upright = false) const {
    const auto& tpl = templates[index];
    const auto& grid = *grids[index];
    const double cap = 3 * options.scale_m;
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    std::vector<Eigen::Vector3d> a(region.size()), b(region.size()),
        normal(region.size(), Eigen::Vector3d::UnitZ());
    std::vector<double> w(region.size());
    TemplateMatch best;
    best.likelihood = std::numeric_limits<double>::infinity();
    for (int s = 0; s < yaw_starts[index]; ++s) {
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.translation() = Eigen::Vector3d(start.x(), start.y(), 0);
      pose.linear() = Eigen::AngleAxisd(2 * kPi * s / options.yaw_starts, Eigen::Vector3d::UnitZ())
                          .toRotationMatrix();
      // Correspondences of the region's points at `pose` and their weights
      // at `scale`: the M-estimator's, or with `support` 1 within the scale
      // and 0 beyond it (exact nearest samples then; the robust iterations
      // take a far point's propagated grid sample).
      auto correspond = [&](const Eigen::Isometry3d& at, double scale, bool support) {
        const Eigen::Isometry3d inv = at.inverse();
        // Outside the grid a point is at least its margin from the surface,
        // outside the band more than the band less half a cell's diagonal:
        // past a scale no larger, weight 0 whichever sample is nearest.
        const bool zero_outside =
            (support || options.estimator == MEstimator::kTukey) && scale <= grid.margin;
        const bool zero_beyond_band = (support || options.estimator == MEstimator::kTukey) &&
                                      scale <= grid.band - grid.cell * std::sqrt(3.0) / 2;
        bool any = false;
        for (std::size_t i = 0; i < region.size(); ++i) {
          const Eigen::Vector3d q = inv * region[i];
          const std::ptrdiff_t cell = grid.cell_of(q);
          b[i] = region[i];
          if (!grid.nearest.empty() && !grid.exact(cell) &&
              (cell < 0 ? zero_outside : zero_beyond_band)) {
            a[i] = region[i];
            w[i] = 0;
            continue;
          }
          int n = 0;
          double r = 0;
          if (support || cell < 0 || grid.exact(cell)) {
            std::tie(n, r) = nearest(index, q, cell, idx, d2);
          } else {
            n = grid.nearest[static_cast<std::size_t>(cell)];
            r = (q - tpl.points[static_cast<std::size_t>(n)]).norm();
          }
          a[i] = tpl.points[static_cast<std::size_t>(n)];
          normal[i] = tpl.normals[static_cast<std::size_t>(n)];
          w[i] = support ? (r < scale ? 1.0 : 0.0) : weight(options.estimator, r, scale);
          any = any || w[i] > 0;
        }
        return any;
      };
      int it = 0;
      for (; it < options.iterations; ++it) {
        const double scale =
            options.scale_m *
            std::max(1.0, 4 * std::pow(0.8, it));  // wide first, then the set scale
        if (!correspond(pose, scale, false)) break;
        const Eigen::Isometry3d next =
            surface_step(pose, a, normal, b, w, options.tangent_weight, upright);
        const double moved =
            (next.translation() - pose.translation()).norm() +
            Eigen::AngleAxisd(next.linear() * pose.linear().transpose()).angle() * 0.05;
        pose = next;
        if (moved < 1e-5 && it > 5) break;
      }
      // Point-to-point least-squares steps on the M-estimator's support
      // (residuals under scale_m weighted 1, the rest 0): the robust weights
      // also discount the noisy inliers, so the robust optimum is not the
      // least-squares one on them; this moves the pose there (the plain
      // RMSE to the samples), outliers staying out.
      for (int k = 0; k < options.final_steps && correspond(pose, options.scale_m, true); ++k)
        pose = kabsch(a, b, w, upright);
      // Score: region -> template and visible template -> region, distances capped at 3 scales.
      const Eigen::Isometry3d inv = pose.inverse();
      double sum_a = 0, sq = 0;
      for (const auto& p : region) {
        const Eigen::Vector3d q = inv * p;
        const double r = nearest(index, q, grid.cell_of(q), idx, d2).second;
        sum_a += std::min(r, cap);
        sq += r * r;
      }
      // Visible template -> region over an even subsample of the template
      // (the mean of a few hundred samples is as good; a plate has thousands).
      double sum_b = 0;
      std::size_t visible = 0;
      const std::size_t stride =
          options.score_points > 0
              ? std::max<std::size_t>(
                    1, tpl.points.size() / static_cast<std::size_t>(options.score_points))
              : 1;
      for (std::size_t k = 0; k < tpl.points.size(); k += stride) {
        const Eigen::Vector3d p = pose * tpl.points[k];
        if (p.z() < 0.005 || (pose.linear() * tpl.normals[k]).dot(camera - p) <= 0 ||
            (observable && !observable(p)))
          continue;
        region_tree.nearestKSearch(
            pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                          static_cast<float>(p.z())),
            1, idx, d2);
        sum_b += std::min(std::sqrt(static_cast<double>(d2[0])), cap);
        ++visible;
      }
      const double lik = 0.5 * (sum_a / static_cast<double>(region.size()) +
                                (visible ? sum_b / static_cast<double>(visible) : cap));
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

TemplateMatcher::TemplateMatcher(const std::vector<api::ObjectTemplate>& templates,
                                 TemplateMatchOptions options)
    : impl_(std::make_unique<Impl>()) {
  if (templates.empty())
    throw PerceptionError(ErrorCode::kBadOption, "templates", "0", "need at least one template");
  if (!(options.scale_m > 0))
    throw PerceptionError(ErrorCode::kBadOption, "scale_m", std::to_string(options.scale_m),
                          "must be > 0");
  if (options.iterations < 1)
    throw PerceptionError(ErrorCode::kBadOption, "iterations", std::to_string(options.iterations),
                          "must be >= 1");
  if (!(options.grid_m >= 0))
    throw PerceptionError(ErrorCode::kBadOption, "grid_m", std::to_string(options.grid_m),
                          "must be >= 0");
  if (options.final_steps < 0)
    throw PerceptionError(ErrorCode::kBadOption, "final_steps", std::to_string(options.final_steps),
                          "must be >= 0");
  if (!(options.tangent_weight >= 0 && options.tangent_weight <= 1)) {
    throw PerceptionError(ErrorCode::kBadOption, "tangent_weight",
                          std::to_string(options.tangent_weight), "must be in [0, 1]");
  }
  if (options.score_points < 0)
    throw PerceptionError(ErrorCode::kBadOption, "score_points",
                          std::to_string(options.score_points), "must be >= 0");
  if (options.yaw_starts < 1)
    throw PerceptionError(ErrorCode::kBadOption, "yaw_starts", std::to_string(options.yaw_starts),
                          "must be >= 1");
  impl_->options = options;
  for (const auto& t : templates) {
    impl_->templates.push_back(sample_template(t, options.spacing_m));
    impl_->trees.emplace_back();
    impl_->trees.back().setInputCloud(to_pcl(impl_->templates.back().points));
    impl_->grids.push_back(shared_grid(impl_->templates.back(), options.grid_m,
                                       options.scale_m + options.grid_m * std::sqrt(3.0) / 2));
    impl_->yaw_starts.push_back(distinct_yaw_starts(impl_->templates.back(), impl_->trees.back(),
                                                    options.yaw_starts, options.spacing_m));
  }
}

TemplateMatcher::~TemplateMatcher() = default;
TemplateMatcher::TemplateMatcher(TemplateMatcher&&) noexcept = default;
TemplateMatcher& TemplateMatcher::operator=(TemplateMatcher&&) noexcept = default;

const std::vector<TemplateSurface>& TemplateMatcher::templates() const noexcept {
  return impl_->templates;
}

namespace {
void check_region(const std::vector<Eigen::Vector3d>& region) {
  if (region.size() < 10)
    throw PerceptionError(ErrorCode::kEmptyCloud, "region",
                          std::to_string(region.size()) + " points", "need at least 10 points");
}
}  // namespace

TemplateMatch TemplateMatcher::match(std::size_t index, const std::vector<Eigen::Vector3d>& region,
                                     const Eigen::Vector3d& start, const Eigen::Vector3d& camera,
                                     const Observable& observable, bool upright) const {
  check_region(region);
  if (index >= impl_->templates.size())
    throw PerceptionError(ErrorCode::kBadOption, "index", std::to_string(index),
                          "no such template");
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(to_pcl(region));
  return impl_->match(index, region, tree, start, camera, observable, upright);
}

std::vector<double> TemplateMatcher::shape_histogram(const std::vector<Eigen::Vector3d>& region,
                                                     const Eigen::Vector3d& start,
                                                     const Eigen::Vector3d& camera) const {
  std::vector<double> h;
  for (const auto& m : match_all(region, start, camera)) h.push_back(m.likelihood);
  return h;
}

}  // namespace pbd::perception

namespace pbd::perception {

std::vector<TemplateMatch> TemplateMatcher::match_all(const std::vector<Eigen::Vector3d>& region,
                                                      const Eigen::Vector3d& start,
                                                      const Eigen::Vector3d& camera,
                                                      const Observable& observable) const {
  check_region(region);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(to_pcl(region));
  std::vector<TemplateMatch> out;
  out.reserve(impl_->templates.size());
  for (std::size_t k = 0; k < impl_->templates.size(); ++k)
    out.push_back(impl_->match(k, region, tree, start, camera, observable));
  return out;
}

std::vector<TemplateMatch> TemplateMatcher::match_all(
    const std::vector<Eigen::Vector3d>& region,
    const std::vector<std::vector<Eigen::Vector3d>>& starts, const Eigen::Vector3d& camera,
    const Observable& observable) const {
  check_region(region);
  const bool one_each =
      starts.size() == impl_->templates.size() &&
      std::none_of(starts.begin(), starts.end(),
                   [](const std::vector<Eigen::Vector3d>& s) { return s.empty(); });
  if (!one_each) {
    throw PerceptionError(
        ErrorCode::kBadOption, "starts", std::to_string(starts.size()) + " lists",
        "need one non-empty list per template (" + std::to_string(impl_->templates.size()) + ")");
  }
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(to_pcl(region));
  std::vector<TemplateMatch> out;
  out.reserve(impl_->templates.size());
  for (std::size_t k = 0; k < impl_->templates.size(); ++k) {
    for (const auto& start : starts[k]) {
      auto m = impl_->match(k, region, tree, start, camera, observable);
      if (out.size() == k)
        out.push_back(m);
      else if (m.likelihood < out[k].likelihood)
        out[k] = m;
    }
  }
  return out;
}

}  // namespace pbd::perception
