#pragma once

// The papers' objects as unions of primitive solids with real dimensions,
// read from data/objects/objects.json (format described in
// data/objects/README.md). Shared by the stereo renderer, the object models
// and the planner's collision objects.

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace pbd::api {

/// Primitive solid of an object part.
enum class Shape { kBox = 0, kCylinder = 1, kSphere = 2 };
/// "box", "cylinder", "sphere".
[[nodiscard]] std::string_view to_string(Shape s) noexcept;

/// One primitive solid of an object, in the object frame.
struct ObjectPart {
  Shape shape = Shape::kBox;
  /// Full extents of the solid in its own frame, m: box edge lengths;
  /// cylinder (2r, 2r, height) with its axis along z; sphere (2r, 2r, 2r).
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  /// Pose of the part's centre in the object frame.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();

  /// Radius of a cylinder or sphere, m (half of size.x()).
  [[nodiscard]] double radius() const noexcept { return size.x() / 2; }
};

/// An object of the catalogue: its geometry (issue 5's "object templates").
/// Not to be confused with api::ObjectModel (object_model.hpp), what the
/// detailed analysis learns about an object at an attention point. The object frame has its origin
/// at the centre of the face it stands on, z up.
struct ObjectTemplate {
  std::string name;                              ///< unique, lower case ("cup")
  std::string description;                       ///< free text
  std::array<std::uint8_t, 3> colour{};          ///< base colour, sRGB
  std::array<std::uint8_t, 3> pattern_colour{};  ///< second colour of the surface pattern, sRGB
  double pattern_scale_m = 0.01;                 ///< feature size of the surface pattern, m
  std::vector<ObjectPart> parts;                 ///< at least one

  /// Axis-aligned bounds of all parts in the object frame, m.
  [[nodiscard]] Eigen::AlignedBox3d bounds() const;
  /// Radius of the smallest vertical cylinder about the object's z axis that
  /// holds all parts (its footprint on the table), m.
  [[nodiscard]] double footprint_radius() const;
  /// True when the point `p` (object frame, m) is inside one of the parts.
  [[nodiscard]] bool contains(const Eigen::Vector3d& p) const;
};

/// The objects of data/objects/objects.json.
struct ObjectCatalog {
  std::vector<ObjectTemplate> objects;

  /// The object called `name`, or nullptr.
  [[nodiscard]] const ObjectTemplate* find(std::string_view name) const noexcept;
  /// Index of the object called `name`; throws InputError if there is none.
  [[nodiscard]] std::size_t index_of(std::string_view name) const;
};

/// Parses a catalogue in the pbd.objects format from `json_text`. Throws
/// InputError naming the field (e.g. "objects[3].parts[1].radius") for an
/// unknown format or version, a missing or non-positive dimension, an unknown
/// shape or a duplicate name.
[[nodiscard]] ObjectCatalog parse_object_catalog(const std::string& json_text);
/// Reads and parses the catalogue at `path`; InputError("path", ...) if it
/// cannot be read.
[[nodiscard]] ObjectCatalog load_object_catalog(const std::string& path);
/// pbd's data folder (objects, robot, models, bundles): $PBD_DATA_DIR when
/// that variable is set, else the source tree's data/ folder this build came from.
[[nodiscard]] std::string default_data_dir();
/// default_data_dir() + "/objects/objects.json".
[[nodiscard]] std::string default_object_catalog_path();

}  // namespace pbd::api
