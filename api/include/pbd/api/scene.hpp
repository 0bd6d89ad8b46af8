#pragma once

// A scene the robot acts in, as data: what perception publishes as the
// current scene (rt/pbd/perception/scene, GET /v1/scene) and what a client
// sends with a task (POST /v1/tasks, scene: {...}). Each object is an entry
// of the object catalogue (objects.hpp) placed on the table; pbd-motion
// turns it into planning geometry. Schema: api/schemas/scene.schema.json.
// Also the JSON of the geometry such documents carry: poses and stereo rigs.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include <Eigen/Geometry>

#include "pbd/api/camera.hpp"
#include "pbd/api/object_model.hpp"

namespace pbd::api {

/// Largest table-frame coordinate and object size a scene may carry, m.
/// No table is that large; beyond it the planning geometry's bounding boxes
/// lose their precision (a 1e300 m box swallows the robot).
inline constexpr double kMaxSceneExtent_m = 10.0;

/// One object standing on the table.
struct SceneObjectEntry {
  /// Unique within the scene ("cup", "obj3"); [A-Za-z0-9_.:-], 1-64 characters.
  std::string id;
  /// Catalogue name (ObjectTemplate::name, e.g. "cup"), or "unknown" for a
  /// region perception could not recognise (planned around as its box).
  std::string label;
  /// Centre of the face the object stands on, table frame, m.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  /// Rotation about the table's z axis, rad.
  double yaw = 0;
  /// Bounding box along the object's x, y, z, m (> 0); for a catalogue
  /// object it may be left zero (the catalogue's geometry is used).
  Eigen::Vector3d dimensions = Eigen::Vector3d::Zero();
  /// Hue histogram as perception saw it (all zero when not measured); used
  /// to tell apart objects of one label.
  std::array<double, kHueBins> hue_histogram{};
};

/// A scene.
struct SceneDescription {
  std::vector<SceneObjectEntry> objects;
  /// OctoMap file (.bt or .ot) of the table in the table frame; empty for none.
  std::string octomap_path;
  /// Increases with every update perception publishes; 0 for a scene a client wrote.
  std::uint64_t revision = 0;
  /// Device time of the frame the scene was built from, s (0 when not from perception).
  double stamp_s = 0;
};

/// {"objects": [{"id", "label", "position": [x, y, z], "yaw", "dimensions": [x, y, z],
/// "hue_histogram": [12]}], "octomap_path", "revision", "stamp_s"}.
[[nodiscard]] nlohmann::json to_json(const SceneDescription& s);
/// Reads a scene; `path` prefixes field names in errors. Throws InputError
/// naming the field (e.g. "scene.objects[2].position") for a missing or
/// mistyped member, a non-finite number, a bad or duplicate id, a position
/// coordinate or dimension beyond ±kMaxSceneExtent_m, a negative dimension
/// or a hue histogram that is not 12 values in [0, 1].
/// "dimensions", "yaw", "hue_histogram", "octomap_path", "revision" and
/// "stamp_s" may be left out.
[[nodiscard]] SceneDescription scene_from_json(const nlohmann::json& j,
                                               const std::string& path = "");

/// A rigid transform as {"translation": [x, y, z] (m), "rotation_xyzw": [x, y, z, w]}
/// (a unit quaternion).
[[nodiscard]] nlohmann::json to_json(const Eigen::Isometry3d& pose);
/// Reads a transform; throws InputError naming the field for a quaternion
/// whose norm is not 1 within 1e-3 (it is then normalised) or a non-finite value.
[[nodiscard]] Eigen::Isometry3d pose_from_json(const nlohmann::json& j,
                                               const std::string& path = "");

/// A stereo rig: {"left": camera, "right": camera, "left_from_right": pose,
/// "table_from_left": pose}, each camera {"width", "height", "fx", "fy", "cx", "cy"} in pixels.
/// The calibration a bundle manifest carries and pbd-perception uses.
[[nodiscard]] nlohmann::json to_json(const StereoRig& rig);
/// Reads a rig; throws InputError naming the field for a missing member, a
/// non-positive size or focal length, or a bad pose.
[[nodiscard]] StereoRig stereo_rig_from_json(const nlohmann::json& j, const std::string& path = "");

}  // namespace pbd::api
