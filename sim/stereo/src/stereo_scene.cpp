#include "pbd/sim/stereo/stereo_scene.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "pbd/api/error.hpp"

namespace pbd::sim {

namespace {

// Rotation whose columns are the camera axes (x right, y down, z forward) in
// the table frame for a camera looking along `forward` with the table's x
// axis to its right.
Eigen::Matrix3d look_rotation(const Eigen::Vector3d& forward) {
  const Eigen::Vector3d z = forward.normalized();
  Eigen::Vector3d x = Eigen::Vector3d::UnitZ().cross(z);  // right of the view, level
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitX();
  x.normalize();
  x = -x;  // UnitZ x forward points left for a camera looking along +y
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  return r;
}

}  // namespace

Eigen::Isometry3d head_camera_pose() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d left_centre(-kHeadBaselineM / 2, -0.5, 0.5);
  t.translation() = left_centre;
  // Parallel cameras: both look along the direction from the pair's midpoint to (0, 0.05, 0).
  t.linear() = look_rotation(Eigen::Vector3d(0, 0.05, 0) -
                             Eigen::Vector3d(0, left_centre.y(), left_centre.z()));
  return t;
}

Eigen::Isometry3d level_camera_pose(const Eigen::Vector3d& position,
                                    const Eigen::Vector3d& forward) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = position;
  t.linear() = look_rotation(forward);
  return t;
}

api::StereoRig head_stereo_rig(int width, int height) {
  if (width <= 0 || height <= 0) {
    throw api::InputError("width", std::to_string(width) + "x" + std::to_string(height),
                          "image size must be positive");
  }
  api::PinholeCamera c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = (width / 2.0) / std::tan(kHeadHorizontalFovRad / 2);
  c.cx = (width - 1) / 2.0;
  c.cy = (height - 1) / 2.0;
  return api::StereoRig::rectified(c, kHeadBaselineM, head_camera_pose());
}

std::vector<Eigen::Vector3d> Chessboard::corners() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(static_cast<std::size_t>(cols) * static_cast<std::size_t>(rows));
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < cols; ++i)
      out.push_back(pose * Eigen::Vector3d(i * square_m, j * square_m, 0));
  }
  return out;
}

Scene sample_scene(const api::ObjectCatalog& catalog, std::uint64_t seed,
                   const SceneSamplerOptions& options) {
  if (catalog.objects.empty())
    throw api::InputError("catalog.objects", "[]", "no objects to place");
  if (options.min_objects < 0 || options.max_objects < options.min_objects) {
    throw api::InputError("options.max_objects", std::to_string(options.max_objects),
                          "must be >= min_objects >= 0");
  }
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ULL + 17);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Scene scene;
  const int max_n = std::min<int>(options.max_objects, static_cast<int>(catalog.objects.size()));
  const int min_n = std::min(options.min_objects, max_n);
  const int n = min_n + static_cast<int>(unit(rng) * (max_n - min_n + 1) * 0.999999);
  std::vector<std::size_t> order(catalog.objects.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<std::pair<Eigen::Vector2d, double>> placed;  // centre, footprint radius
  const Eigen::Vector2d lo = options.region.min(), hi = options.region.max();
  for (int k = 0; k < n; ++k) {
    const std::size_t model = order[static_cast<std::size_t>(k)];
    const double r = catalog.objects[model].footprint_radius();
    for (int attempt = 0; attempt < 200; ++attempt) {
      const Eigen::Vector2d c(lo.x() + unit(rng) * (hi.x() - lo.x()),
                              lo.y() + unit(rng) * (hi.y() - lo.y()));
      const bool free = std::all_of(placed.begin(), placed.end(), [&](const auto& p) {
        return (p.first - c).norm() >= p.second + r + options.gap_m;
      });
      if (!free) continue;
      placed.emplace_back(c, r);
      PlacedObject o;
      o.model = model;
      o.pose = Eigen::Isometry3d::Identity();
      o.pose.translation() = Eigen::Vector3d(c.x(), c.y(), 0);
      o.pose.linear() =
          Eigen::AngleAxisd(unit(rng) * 2 * std::numbers::pi, Eigen::Vector3d::UnitZ())
              .toRotationMatrix();
      scene.objects.push_back(o);
      break;
    }
  }
  if (unit(rng) < options.occluder_probability) {
    Occluder occ;
    occ.hand = Eigen::Vector3d(lo.x() + unit(rng) * (hi.x() - lo.x()),
                               lo.y() + unit(rng) * (hi.y() - lo.y()), 0.10 + 0.15 * unit(rng));
    // The demonstrator sits across the table: the arm comes from +y.
    occ.elbow = occ.hand + Eigen::Vector3d(-0.12 + 0.24 * unit(rng), 0.28, 0.08 + 0.1 * unit(rng));
    scene.occluder = occ;
  }
  return scene;
}

std::vector<Chessboard> sample_chessboard_poses(const api::StereoRig& rig, int count,
                                                std::uint64_t seed, const Chessboard& board) {
  std::mt19937_64 rng(seed * 0xD1B54A32D192ED03ULL + 5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Chessboard> out;
  const Eigen::Isometry3d right_in_left = rig.left_from_right;
  const double margin = 8;  // pixels from the border, for the corner finder's window
  const auto inside = [&](const api::PinholeCamera& cam, const Eigen::Vector3d& p) {
    if (p.z() <= 0.05) return false;
    const Eigen::Vector2d px = cam.project(p);
    return px.x() >= margin && px.y() >= margin && px.x() <= cam.width - 1 - margin &&
           px.y() <= cam.height - 1 - margin;
  };
  for (int attempt = 0; attempt < 100000 && static_cast<int>(out.size()) < count; ++attempt) {
    // Board centre in the left camera frame, then tilt; the board faces the camera (its -z towards
    // it).
    const double dist = 0.45 + 0.35 * unit(rng);
    const Eigen::Vector3d centre((unit(rng) - 0.5) * 0.4 * dist, (unit(rng) - 0.5) * 0.3 * dist,
                                 dist);
    const double roll = (unit(rng) - 0.5) * 0.4, tilt_x = (unit(rng) - 0.5) * 1.0,
                 tilt_y = (unit(rng) - 0.5) * 1.0;
    Eigen::Matrix3d r = (Eigen::AngleAxisd(tilt_x, Eigen::Vector3d::UnitX()) *
                         Eigen::AngleAxisd(tilt_y, Eigen::Vector3d::UnitY()) *
                         Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()))
                            .toRotationMatrix();
    Eigen::Isometry3d left_from_board = Eigen::Isometry3d::Identity();
    left_from_board.linear() = r;
    const Eigen::Vector3d mid((board.cols - 1) * board.square_m / 2,
                              (board.rows - 1) * board.square_m / 2, 0);
    left_from_board.translation() = centre - r * mid;
    Chessboard b = board;
    b.pose = rig.table_from_left * left_from_board;
    bool ok = true;
    for (int j = -1; j <= board.rows && ok; ++j) {
      for (int i = -1; i <= board.cols && ok; ++i) {
        // The outer squares' corners too, so that the whole board is in view.
        const Eigen::Vector3d pl =
            left_from_board * Eigen::Vector3d(i * board.square_m, j * board.square_m, 0);
        ok = inside(rig.left, pl) && inside(rig.right, right_in_left.inverse() * pl);
      }
    }
    if (ok) out.push_back(b);
  }
  return out;
}

}  // namespace pbd::sim
