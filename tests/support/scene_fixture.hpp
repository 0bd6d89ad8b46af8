#pragma once

// A table scene for the planning tests: the table in front of the robot,
// a cup, a box, and an octomap of what the cameras see on the table.

#include <octomap/OcTree.h>

#include <memory>

#include "pbd/planning/collision/scene.hpp"

namespace pbd::planning::test {

/// Table top centre at (0.75, 0, 0.75), 0.8 x 1.2 m.
Table table();
/// Cylinder "cup" (r 0.04, h 0.12) at (0.65, -0.15) and box "box" (0.08 x
/// 0.08 x 0.15) at (0.70, 0.15), standing on the table (2 mm above it, as
/// perception would place them: not touching).
Scene table_scene();
/// An octomap (2 cm voxels) of the surfaces of the scene's objects plus an
/// unmodelled block (6 cm cube centred at `block`).
std::shared_ptr<octomap::OcTree> table_octomap(const Scene& scene, const Eigen::Vector3d& block);

}  // namespace pbd::planning::test
