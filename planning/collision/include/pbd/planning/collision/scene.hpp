#pragma once

// What the robot plans around: the table, the objects on it (named, with a
// primitive shape and a pose), objects held in a hand, and the occupancy
// map of the table from perception (an octomap::OcTree, only forward
// declared here: pbd's public headers do not include OctoMap).

#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pbd/planning/robot/geometry.hpp"

namespace octomap {
class OcTree;
}

namespace pbd::planning {

/// A named object: `pose` is the shape's frame in the robot's root frame
/// (upright: z up through the shape's centre).
struct SceneObject {
  std::string name;
  Shape shape;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
};

/// The table: a slab whose top surface is the x-y plane of `pose` (the
/// table frame, root frame coordinates), centred on its origin.
struct Table {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  Eigen::Vector2d size = Eigen::Vector2d(0.7, 1.2);  ///< m along table x and y
  double thickness = 0.04;                           ///< m, below the top surface
};

/// An object held in a hand: its pose relative to `link`, and the robot
/// links it may touch (the hand's fingers and palm).
struct AttachedObject {
  SceneObject object;  ///< pose in the frame of `link`
  int link = -1;
  std::vector<int> touch_links;
};

/// Voxels of the octomap inside a known object or the table (grown by
/// `padding`) are the objects themselves, seen by the cameras: they are
/// dropped so that the map does not block grasping what it shows.
struct OctomapOptions {
  bool clear_known_objects = true;
  double padding = 0.02;  ///< m
};

class Scene {
 public:
  void set_table(const Table& t);
  void clear_table() { table_.reset(); }
  [[nodiscard]] const std::optional<Table>& table() const noexcept { return table_; }

  /// Throws PlanningError kBadRequest for an empty or duplicate name or a
  /// non-finite pose.
  void add_object(const SceneObject& o);
  /// These throw PlanningError kUnknownObject for a name not in the scene
  /// (attached objects count as in the scene).
  void remove_object(const std::string& name);
  void move_object(const std::string& name, const Eigen::Isometry3d& pose);
  [[nodiscard]] const SceneObject& object(const std::string& name) const;
  [[nodiscard]] bool has_object(const std::string& name) const noexcept;
  [[nodiscard]] const std::vector<SceneObject>& objects() const noexcept { return objects_; }

  /// Moves a free object into the hand: from now on it moves with `link`,
  /// whose pose (root frame) is `link_pose`; it may touch `touch_links`.
  void attach(const std::string& name, int link, const Eigen::Isometry3d& link_pose,
              std::vector<int> touch_links);
  /// Puts an attached object back into the scene where `link_pose` holds it.
  void detach(const std::string& name, const Eigen::Isometry3d& link_pose);
  [[nodiscard]] const std::vector<AttachedObject>& attached() const noexcept { return attached_; }
  /// The attached object called `name`, or nullptr.
  [[nodiscard]] const AttachedObject* attached_object(const std::string& name) const noexcept;

  /// The occupancy map of the table in the root frame. With
  /// options.clear_known_objects the map is copied without the voxels inside
  /// the table and the objects as they are now. nullptr removes it.
  void set_octomap(const std::shared_ptr<const octomap::OcTree>& map,
                   const OctomapOptions& options = {});
  [[nodiscard]] const std::shared_ptr<const octomap::OcTree>& octomap() const noexcept {
    return octomap_;
  }

 private:
  std::optional<Table> table_;
  std::vector<SceneObject> objects_;
  std::vector<AttachedObject> attached_;
  std::shared_ptr<const octomap::OcTree> octomap_;
};

}  // namespace pbd::planning
