#include "pbd/planning/robot/geometry.hpp"

#include <cmath>
#include <string>

#include "pbd/api/error.hpp"

namespace pbd::planning {
namespace {

void check_dim(const char* field, double v) {
  if (!std::isfinite(v) || v <= 0)
    throw api::InputError(field, std::to_string(v), "must be a positive length in metres");
}

}  // namespace

Shape Shape::box(double x, double y, double z) {
  check_dim("shape.box.x", x);
  check_dim("shape.box.y", y);
  check_dim("shape.box.z", z);
  return Shape{Type::kBox, Eigen::Vector3d(x, y, z)};
}

Shape Shape::cylinder(double radius, double length) {
  check_dim("shape.cylinder.radius", radius);
  check_dim("shape.cylinder.length", length);
  return Shape{Type::kCylinder, Eigen::Vector3d(radius, length, 0)};
}

Shape Shape::sphere(double radius) {
  check_dim("shape.sphere.radius", radius);
  return Shape{Type::kSphere, Eigen::Vector3d(radius, 0, 0)};
}

double Shape::bounding_radius() const noexcept {
  switch (type) {
    case Type::kBox:
      return (size / 2).norm();
    case Type::kCylinder:
      return std::hypot(size.x(), size.y() / 2);
    case Type::kSphere:
      return size.x();
  }
  return 0;
}

Eigen::Vector3d Shape::half_extents() const noexcept {
  switch (type) {
    case Type::kBox:
      return size / 2;
    case Type::kCylinder:
      return Eigen::Vector3d(size.x(), size.x(), size.y() / 2);
    case Type::kSphere:
      return Eigen::Vector3d::Constant(size.x());
  }
  return Eigen::Vector3d::Zero();
}

std::string_view to_string(Shape::Type t) noexcept {
  switch (t) {
    case Shape::Type::kBox:
      return "box";
    case Shape::Type::kCylinder:
      return "cylinder";
    case Shape::Type::kSphere:
      return "sphere";
  }
  return "unknown";
}

}  // namespace pbd::planning
