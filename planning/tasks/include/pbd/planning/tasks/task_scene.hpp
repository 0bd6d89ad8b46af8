#pragma once

// From the data a task request carries to what the planner works on: the
// planning Scene of an api::SceneDescription (the table, each object's
// catalogue geometry or its box, the octomap file), and the binding of a
// task model's object models to the objects of that new scene (by label,
// then hue histogram and size, one to one).
//
// Frames: a SceneDescription is in the table frame of api/task_model.hpp;
// TableSetup::pose places that frame in the robot's root frame
// (base_link), where the Scene lives.

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "pbd/api/objects.hpp"
#include "pbd/api/result.hpp"
#include "pbd/api/scene.hpp"
#include "pbd/api/task_model.hpp"
#include "pbd/planning/collision/scene.hpp"
#include "pbd/planning/tasks/task_planner.hpp"

namespace pbd::planning {

/// Where the table stands for the robot.
struct TableSetup {
  /// The task model's table frame (origin at the table-top centre, z up) in
  /// the robot's root frame. The default puts the robot where the
  /// demonstrator stood: table +y (away from the demonstrator) is the
  /// robot's forward +x, table +x (the demonstrator's right) the robot's
  /// right (-y); the table-top centre 0.75 m ahead at 0.75 m height.
  Eigen::Isometry3d pose = default_pose();
  Eigen::Vector2d size = Eigen::Vector2d(1.2, 0.8);  ///< m along table x and y
  double thickness = 0.04;                           ///< m, below the top
  /// m between an object's base and the table top in the planning scene,
  /// as perception places objects (standing exactly on the table would be
  /// a contact the planner reports as a collision).
  double clearance = 0.002;

  /// Yaw -90 degrees, table-top centre at (0.75, 0, 0.75).
  [[nodiscard]] static Eigen::Isometry3d default_pose();
};

/// The planning geometry of one scene entry, in its object frame (origin
/// at the centre of the face it stands on, z up): for a catalogue label,
/// one primitive: the template's largest part (by volume) stretched over
/// the template's full height (a cup's handle and a bottle's neck are
/// left out sideways, kept in height); with non-zero `dimensions`, that
/// primitive scaled to them. For "unknown", the box of `dimensions`.
/// `centre` receives the shape centre in the object frame. Throws
/// api::InputError naming `field` + ".label" for a label neither in the
/// catalogue nor "unknown", `field` + ".dimensions" for "unknown" without
/// all three dimensions.
[[nodiscard]] Shape object_shape(const api::SceneObjectEntry& entry,
                                 const api::ObjectCatalog& catalog, const std::string& field,
                                 Eigen::Vector3d& centre);

/// The planning scene of `description`: the table, one SceneObject per
/// entry named by its id (object_shape() at its position and yaw), and the
/// octomap file (table frame) moved into the root frame, without the voxels
/// of the table and the known objects. Throws api::InputError naming the
/// field ("scene.objects[2].label", "scene.octomap_path": unreadable or not
/// an OcTree file).
[[nodiscard]] Scene build_scene(const api::SceneDescription& description,
                                const api::ObjectCatalog& catalog, const TableSetup& table = {});

/// Matching settings.
struct MatchOptions {
  /// Weight of the relative size difference against the hue histogram
  /// distance (both in [0, 1]) in a pairing's cost.
  double size_weight = 0.5;
  /// Two bindings whose total costs differ by less than this are the same
  /// to the matcher: the objects they swap are ambiguous.
  double ambiguity_margin = 0.05;
};

/// One object model bound to a scene object, and how well they agree.
struct BoundObject {
  std::string model_object;  ///< ObjectModel::id
  std::string label;
  std::string scene_object;  ///< SceneObjectEntry::id
  double hue_distance =
      0;  ///< half the L1 distance of the histograms, [0, 1]; 0.5 when either was not measured
  double size_difference =
      0;  ///< mean relative difference of the sorted extents, [0, 1]; 0.5 when either is unknown
};

/// Why the scene does not have what the task needs.
struct MatchFailure {
  std::string model_object;  ///< the object model that could not be bound
  std::string label;
  std::string field = "scene.objects";  ///< the request field at fault
  /// "the task needs a 'bottle' (obj1) and the scene has none", or which
  /// scene objects look alike.
  std::string message;
};

struct MatchResult {
  ObjectBinding binding;             ///< model object id -> scene object id
  std::vector<BoundObject> objects;  ///< in the order of TaskModel::objects
};

/// Binds every object model of `task` to a distinct object of `scene` with
/// the same label, choosing among same-label objects the assignment of
/// least total cost (hue histogram distance plus size_weight times size
/// difference; every assignment is searched, or, past 200000 assignments
/// of one label, each model object takes its cheapest free one in turn). Scene objects without
/// dimensions take their catalogue template's. Fails when a label has
/// fewer scene objects than model objects, or when another assignment is
/// within ambiguity_margin of the best and binds a model object elsewhere
/// (the failure names that object and the look-alikes).
[[nodiscard]] api::Result<MatchResult, MatchFailure> match_objects(
    const api::TaskModel& task, const api::SceneDescription& scene,
    const api::ObjectCatalog& catalog, const MatchOptions& options = {});

}  // namespace pbd::planning
