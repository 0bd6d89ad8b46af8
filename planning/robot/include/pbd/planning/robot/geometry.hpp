#pragma once

// Primitive shapes, shared by the robot's collision geometry and the scene's
// objects (the grasp planner picks grasps by shape).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string_view>

namespace pbd::planning {

/// A box, cylinder or sphere centred on its frame's origin. A cylinder's
/// axis is the frame's z axis (as in URDF).
struct Shape {
  enum class Type { kBox = 0, kCylinder = 1, kSphere = 2 };
  Type type = Type::kSphere;
  /// kBox: full extents along x, y, z; kCylinder: (radius, length, 0);
  /// kSphere: (radius, 0, 0). Metres.
  Eigen::Vector3d size = Eigen::Vector3d::Zero();

  /// Throw api::InputError for a non-positive or non-finite dimension.
  static Shape box(double x, double y, double z);
  static Shape cylinder(double radius, double length);
  static Shape sphere(double radius);

  /// Radius of the smallest sphere about the origin that holds the shape, m.
  [[nodiscard]] double bounding_radius() const noexcept;
  /// Half extents of the shape's axis-aligned box in its own frame, m.
  [[nodiscard]] Eigen::Vector3d half_extents() const noexcept;
};

/// "box", "cylinder", "sphere".
[[nodiscard]] std::string_view to_string(Shape::Type t) noexcept;

}  // namespace pbd::planning
