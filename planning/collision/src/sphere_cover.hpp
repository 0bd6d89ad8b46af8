#pragma once

// Private to pbd::planning::collision: the sphere model (VAMP-style). Every
// robot body (link primitive or held object) is covered by at most
// kMaxSpheres spheres, generated once from its primitive, that hold all of
// it. A sphere's distance to a box, cylinder or sphere has a closed form, so
// the union's distance to a fixed body is exact and only ever smaller than
// the body's own: sphere-free is collision-free, and a sphere clearance is a
// true lower bound. The spheres overhang a shape by up to about a centimetre
// at box edges and cylinder caps, so against a fixed primitive the bound
// from its face planes is taken too (bodies.hpp: plane_bound(), exact where
// the nearest points are on a face); where neither tells, FCL decides.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pbd/planning/robot/geometry.hpp"

namespace pbd::planning::collision_detail {

/// Most spheres of one body's cover.
constexpr int kMaxSpheres = 64;

/// Sphere centres (3 x n, one row per axis: structure of arrays, so that
/// Eigen vectorises along the spheres) and radii, in fixed-capacity storage:
/// queries never allocate. m, in the frame the owner says.
using Centres = Eigen::Array<double, 3, Eigen::Dynamic, Eigen::RowMajor, 3, kMaxSpheres>;
using Row = Eigen::Array<double, 1, Eigen::Dynamic, Eigen::RowMajor, 1, kMaxSpheres>;

/// The cover of one primitive, in its shape frame.
struct Spheres {
  Centres centres;  ///< shape frame, m
  Row radii;        ///< m
  Row outside;      ///< 0 where the centre lies in the shape, +inf where not
};

/// The spheres (at most kMaxSpheres) that hold all of `s`: one for a
/// sphere, spheres on the axis for a long cylinder (reaching at most 3 mm
/// beyond its side), a grid of cells for a box or a flat cylinder, each cell
/// in the sphere through its corners.
[[nodiscard]] Spheres cover(const Shape& s);

/// Centres `c` moved by `t` into `out`, one row at a time (coefficient-wise:
/// vectorised). Inline: it runs for every pair the spheres measure.
inline void transform(const Eigen::Isometry3d& t, const Centres& c, Centres& out) {
  const auto& R = t.linear();
  const auto& p = t.translation();
  out.resize(3, c.cols());
  for (int k = 0; k < 3; ++k)
    out.row(k) = R(k, 0) * c.row(0) + R(k, 1) * c.row(1) + R(k, 2) * c.row(2) + p[k];
}

}  // namespace pbd::planning::collision_detail
