#pragma once

// Scenes for the stereo renderer (stereo_renderer.hpp): the robot head's
// calibrated stereo pair, the table, the papers' objects placed by pose, an
// optional hand-and-arm occluder and a calibration chessboard; and a seeded
// sampler of table scenes (Ogawara et al. §3.4, §5.1; Ekvall & Kragic §VI).
//
// Frames: the table frame has its origin at the centre of the table top, z
// up, x to the robot's right, y away from the robot (towards the human
// demonstrator across the table). Metres and radians throughout.

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <vector>

#include "pbd/api/camera.hpp"
#include "pbd/api/objects.hpp"

namespace pbd::sim {

/// Baseline of the head's stereo pair, m.
inline constexpr double kHeadBaselineM = 0.09;
/// Horizontal field of view of the head cameras, rad (about 58.5 degrees).
inline constexpr double kHeadHorizontalFovRad = 1.0207;

/// Pose of the head's left camera in the table frame: 0.5 m above the table
/// top, 0.5 m back from its centre, looking down at (0, 0.05, 0), so that the
/// working area lies in the paper's valid range of 510-1010 mm.
[[nodiscard]] Eigen::Isometry3d head_camera_pose();

/// Pose in the table frame of a level camera (its x axis parallel to the
/// table top, to the table's +x) at `position` looking along `forward`, m.
[[nodiscard]] Eigen::Isometry3d level_camera_pose(const Eigen::Vector3d& position,
                                                  const Eigen::Vector3d& forward);

/// The head's rectified stereo pair at `width` x `height` pixels (280x200
/// is the paper's depth resolution; 640x480 the full one): square pixels,
/// horizontal field of view kHeadHorizontalFovRad, principal point at the
/// image centre, baseline kHeadBaselineM, left camera at head_camera_pose().
[[nodiscard]] api::StereoRig head_stereo_rig(int width = 280, int height = 200);

/// The table: a box whose top face is the table frame's z = 0 plane, on a
/// floor `height_m` below.
struct TableGeometry {
  double size_x_m = 1.2;      ///< extent along x, m
  double size_y_m = 0.8;      ///< extent along y, m
  double thickness_m = 0.03;  ///< top thickness, m
  double height_m = 0.72;     ///< table top above the floor, m
};

/// One catalogue object in a scene.
struct PlacedObject {
  std::size_t model = 0;  ///< index into the ObjectCatalog
  /// Pose of the object frame in the table frame (z = 0 and a yaw: standing on the table).
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
};

/// A human forearm and hand reaching over the table (an occluder, label
/// kOccluderId): a cylinder from the elbow to the wrist and a flat box for
/// the hand beyond the wrist, palm down.
struct Occluder {
  Eigen::Vector3d hand = Eigen::Vector3d(0, 0.1, 0.15);   ///< centre of the hand, table frame, m
  Eigen::Vector3d elbow = Eigen::Vector3d(0, 0.45, 0.3);  ///< elbow, table frame, m
  double forearm_radius_m = 0.035;
};

/// A calibration chessboard (OpenCV's convention): `cols` x `rows` inner
/// corners `square_m` apart; corner (i, j) at (i * square_m, j * square_m, 0)
/// in the board frame, squares filling [-square, cols * square] x
/// [-square, rows * square], a white margin of one square around them.
struct Chessboard {
  int cols = 9;             ///< inner corners along the board's x
  int rows = 6;             ///< inner corners along the board's y
  double square_m = 0.025;  ///< square edge, m
  /// Pose of the board frame in the table frame; the board's black and white
  /// face is its z = 0 plane and faces its -z axis.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();

  /// The inner corners in the table frame, row by row (OpenCV's order).
  [[nodiscard]] std::vector<Eigen::Vector3d> corners() const;
};

/// Everything the renderer draws.
struct Scene {
  bool table_visible =
      true;  ///< false: no table and no floor (a grey backdrop instead), for calibration renders
  TableGeometry table;
  std::vector<PlacedObject> objects;  ///< object i gets label kFirstObjectId + i
  std::optional<Occluder> occluder;
  std::optional<Chessboard> chessboard;
};

/// How sample_scene() draws scenes.
struct SceneSamplerOptions {
  int min_objects = 3;                ///< objects per scene, at least
  int max_objects = 6;                ///< objects per scene, at most (no object twice)
  double occluder_probability = 0.3;  ///< chance of a hand and arm over the table
  /// Region of the table where object centres are placed, table frame, m.
  Eigen::AlignedBox2d region =
      Eigen::AlignedBox2d(Eigen::Vector2d(-0.28, -0.12), Eigen::Vector2d(0.28, 0.3));
  double gap_m = 0.015;  ///< least gap between two objects' footprints, m
};

/// A random table scene from `catalog`, deterministic for a seed: objects
/// standing upright at random yaw without touching each other, and maybe an
/// occluder. Held-out evaluation scenes use seeds no test or tuning uses.
[[nodiscard]] Scene sample_scene(const api::ObjectCatalog& catalog, std::uint64_t seed,
                                 const SceneSamplerOptions& options = {});

/// Chessboard views for calibration: `count` boards at random poses in front
/// of `rig` (0.45-0.8 m away, tilted up to about 30 degrees), every corner
/// inside both images, deterministic for a seed.
[[nodiscard]] std::vector<Chessboard> sample_chessboard_poses(const api::StereoRig& rig, int count,
                                                              std::uint64_t seed,
                                                              const Chessboard& board = {});

}  // namespace pbd::sim
