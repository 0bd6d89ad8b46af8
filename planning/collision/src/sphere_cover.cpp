#include "sphere_cover.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace pbd::planning::collision_detail {
namespace {

// How far a long cylinder's spheres may reach beyond its side (m).
constexpr double kCoverTolerance = 0.003;

// Cells of a grid over the box [-h, h] (cells about `edge` long, at most
// kMaxSpheres of them), each in the sphere through its corners, where
// `keep(centre, half)` says the cell meets the shape.
template <class Keep>
void cover_grid(const Eigen::Vector3d& h, double edge, Keep&& keep,
                std::vector<Eigen::Vector4d>& out) {
  Eigen::Array3i n;
  for (;; edge *= 1.25) {
    for (int i = 0; i < 3; ++i)
      n[i] = std::max(1, static_cast<int>(std::ceil(2 * h[i] / edge - 1e-9)));
    if (n.prod() <= kMaxSpheres) break;
  }
  const Eigen::Vector3d a = h.array() / n.cast<double>();
  for (int i = 0; i < n[0]; ++i)
    for (int j = 0; j < n[1]; ++j)
      for (int k = 0; k < n[2]; ++k) {
        const Eigen::Vector3d c =
            -h + Eigen::Vector3d((2 * i + 1) * a.x(), (2 * j + 1) * a.y(), (2 * k + 1) * a.z());
        if (keep(c, a)) out.emplace_back(c.x(), c.y(), c.z(), a.norm());
      }
}

// A cylinder's cover (centre, radius each).
void cover_cylinder(const Shape& s, const Eigen::Vector3d& h, std::vector<Eigen::Vector4d>& out) {
  const double r = s.size.x();
  if (2 * h.z() >= r) {
    // Long: spheres on the axis, each through the rims of its slice.
    const double most = std::sqrt((r + kCoverTolerance) * (r + kCoverTolerance) - r * r);
    const int k = std::clamp(static_cast<int>(std::ceil(h.z() / most)), 1, kMaxSpheres);
    const double p = h.z() / k;
    for (int i = 0; i < k; ++i) out.emplace_back(0, 0, -h.z() + (2 * i + 1) * p, std::hypot(r, p));
    return;
  }
  // Flat (a disc): one layer of square cells, those that meet the disc.
  cover_grid(
      h, std::max(2 * h.z(), 0.01),
      [r](const Eigen::Vector3d& c, const Eigen::Vector3d& a) {
        const double dx = std::max(std::abs(c.x()) - a.x(), 0.0),
                     dy = std::max(std::abs(c.y()) - a.y(), 0.0);
        return dx * dx + dy * dy < r * r;
      },
      out);
}

}  // namespace

Spheres cover(const Shape& s) {
  std::vector<Eigen::Vector4d> out;  // centre, radius
  const Eigen::Vector3d h = s.half_extents();
  switch (s.type) {
    case Shape::Type::kSphere:
      out.emplace_back(0, 0, 0, s.size.x());
      break;
    case Shape::Type::kCylinder:
      cover_cylinder(s, h, out);
      break;
    case Shape::Type::kBox:
      cover_grid(
          h, std::clamp(h.minCoeff(), 0.01, 0.04),
          [](const Eigen::Vector3d&, const Eigen::Vector3d&) { return true; }, out);
      break;
  }
  Spheres sp;
  const auto n = static_cast<Eigen::Index>(out.size());
  sp.centres.resize(3, n);
  sp.radii.resize(n);
  sp.outside.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d c = out[static_cast<std::size_t>(i)].head<3>();
    sp.centres.col(i) = c;
    sp.radii[i] = out[static_cast<std::size_t>(i)].w();
    const bool in = s.type != Shape::Type::kCylinder || std::hypot(c.x(), c.y()) <= s.size.x();
    sp.outside[i] = in ? 0.0 : std::numeric_limits<double>::infinity();
  }
  return sp;
}

}  // namespace pbd::planning::collision_detail
