#pragma once

// Assembly demonstrations for the behaviour level (Ogawara et al. §4, §6.2):
// time-stamped 6-DOF trajectories of a manipulated polyhedral object and of
// the environment objects, with their polyhedral models, as a stereo tracker
// (3DTM) would report them: peg-in-hole, putting a box on a table, sliding a
// block along a wall into a corner. Poses carry Gaussian noise; the scripted
// sub-skill sequence comes with each recording as ground truth. Seeded: a
// seed changes where the object starts, the tilt, the speed and the noise.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "pbd/api/behaviour_model.hpp"

namespace pbd::sim {

/// A convex polyhedron (object frame, m): vertices and counter-clockwise
/// (seen from outside) face loops.
struct PolyhedronData {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::vector<int>> faces;
};

/// Axis-aligned box with full sizes `size` centred on `centre`, m.
[[nodiscard]] PolyhedronData box_polyhedron(
    const Eigen::Vector3d& size, const Eigen::Vector3d& centre = Eigen::Vector3d::Zero());

/// One object (or convex part of one) and its trajectory.
struct TrackedObject {
  std::string id;     ///< part id, e.g. "hole.wall_px"
  std::string model;  ///< object model id the part belongs to, e.g. "hole"
  PolyhedronData shape;
  std::vector<Eigen::Isometry3d> poses;  ///< measured (noisy) pose in the table frame per stamp
  std::vector<Eigen::Isometry3d> true_poses;  ///< noise-free pose per stamp
};

/// The three scripted tasks.
enum class AssemblyTask {
  kPegInHole = 0,   ///< square peg into a flush square hole, then onto its bottom (§6.2)
  kBoxOnTable = 1,  ///< tilted box lowered onto one edge, then turned down onto its face
  kBlockIntoCorner =
      2  ///< block put on the table, slid against a wall, then along it into the corner
};

/// Pose noise of the tracker, applied to every object at every stamp.
struct PoseNoise {
  double position_m = 0;    ///< standard deviation per axis, m
  double rotation_rad = 0;  ///< standard deviation of the rotation angle per axis, rad
};

/// One recorded demonstration.
struct AssemblyRecording {
  std::vector<double> stamps_s;  ///< strictly increasing, s
  TrackedObject moved;
  std::vector<TrackedObject> environment;
  /// The sub-skills the script performs (kind, direction, objects; times
  /// are the scripted motion's start and end).
  std::vector<api::SubSkill> truth;
};

/// Records one demonstration of `task` at `rate_hz`.
/// @throws std::invalid_argument if rate_hz is not > 0 or a noise level is negative.
[[nodiscard]] AssemblyRecording record_assembly(AssemblyTask task, const PoseNoise& noise,
                                                std::uint64_t seed, double rate_hz = 50.0);

}  // namespace pbd::sim
