#pragma once

// The robot: links, joints and collision geometry from a URDF (parsed with
// urdfdom), planning groups, end effectors, named states, acceleration
// limits and disabled collision pairs from an SRDF-style file. Immutable
// once loaded (Pinocchio's Model); per-query work lives in KinematicsData.
//
// The platform pbd ships is data/robot/pbd_dual_pa10.{urdf,srdf}: two
// PA10-7C arms on a torso, a 4-finger right and a 3-finger left hand, a
// pan/tilt head with the stereo camera (see data/robot/README.md).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "pbd/api/hand.hpp"
#include "pbd/planning/robot/geometry.hpp"

namespace pbd::planning {

/// One collision primitive of a link, in the link's frame.
struct LinkGeometry {
  Shape shape;
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  ///< shape frame in the link frame
};

struct Link {
  std::string name;
  int parent_joint = -1;  ///< index into RobotModel::joints(); -1 for the root
  std::vector<LinkGeometry> collision;
};

enum class JointType { kFixed, kRevolute, kPrismatic };

struct Joint {
  std::string name;
  JointType type = JointType::kFixed;
  int parent_link = -1;
  int child_link = -1;
  Eigen::Isometry3d origin =
      Eigen::Isometry3d::Identity();                ///< child frame at zero in the parent frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< unit, in the joint (child) frame
  int variable = -1;            ///< index in a state vector; -1 for a fixed joint
  double lower = 0, upper = 0;  ///< rad (revolute) or m (prismatic)
  double max_velocity = 0;      ///< rad/s or m/s, from the URDF
  double max_acceleration = 0;  ///< rad/s^2 or m/s^2, from the SRDF joint_property
};

/// A planning group: its movable joints as state-vector indices, and for a
/// chain its base and tip links.
struct Group {
  std::string name;
  std::vector<int> variables;  ///< in chain order, base to tip
  int base_link = -1;          ///< -1 unless the group is (or is made of) one chain
  int tip_link = -1;           ///< -1 unless the group is one chain
};

struct EndEffector {
  std::string name;
  int parent_link = -1;      ///< the tool frame the hand hangs on (e.g. right_tcp)
  std::string group;         ///< the hand's joints
  std::string parent_group;  ///< the arm that carries it
};

class RobotModel {
 public:
  /// Reads a URDF and its SRDF-style companion. Throws PlanningError:
  /// kRobotFile (unreadable, not XML, rejected by urdfdom), kMissingLink (a
  /// joint, group or disabled pair names a link the URDF lacks),
  /// kMissingJoint (a group, group state or joint property names a joint the
  /// URDF lacks), kMissingGroup (a group names an undefined subgroup).
  static RobotModel load(const std::filesystem::path& urdf, const std::filesystem::path& srdf);
  /// As load(), from the XML text of both files.
  static RobotModel from_xml(const std::string& urdf_xml, const std::string& srdf_xml);

  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  /// Links, parents before children (link 0 is the root).
  [[nodiscard]] const std::vector<Link>& links() const noexcept { return links_; }
  /// Joints, in the order of their child links.
  [[nodiscard]] const std::vector<Joint>& joints() const noexcept { return joints_; }
  /// Number of movable joints: the size of a state vector.
  [[nodiscard]] int variable_count() const noexcept {
    return static_cast<int>(variable_joint_.size());
  }
  /// Joint index of state-vector entry `v`.
  [[nodiscard]] const Joint& variable_joint(int v) const {
    return joints_.at(static_cast<std::size_t>(variable_joint_.at(static_cast<std::size_t>(v))));
  }
  [[nodiscard]] std::vector<std::string> variable_names() const;

  /// Throw PlanningError kMissingLink / kMissingJoint / kMissingGroup.
  [[nodiscard]] int link_index(const std::string& name) const;
  [[nodiscard]] int joint_index(const std::string& name) const;
  [[nodiscard]] const Group& group(const std::string& name) const;
  [[nodiscard]] bool has_group(const std::string& name) const noexcept {
    return groups_.count(name) > 0;
  }
  [[nodiscard]] const std::map<std::string, Group>& groups() const noexcept { return groups_; }
  [[nodiscard]] const std::vector<EndEffector>& end_effectors() const noexcept {
    return end_effectors_;
  }

  /// Joint limits and velocity/acceleration limits, one entry per variable.
  [[nodiscard]] const Eigen::VectorXd& lower() const noexcept { return lower_; }
  [[nodiscard]] const Eigen::VectorXd& upper() const noexcept { return upper_; }
  [[nodiscard]] const Eigen::VectorXd& max_velocity() const noexcept { return max_velocity_; }
  [[nodiscard]] const Eigen::VectorXd& max_acceleration() const noexcept {
    return max_acceleration_;
  }

  /// The state with every variable at 0 clamped into its limits, then every
  /// SRDF group state called "home" applied. Size variable_count().
  [[nodiscard]] Eigen::VectorXd default_state() const;
  /// `state` with the SRDF group state `name` applied (every group that has
  /// one by that name). Throws PlanningError kBadRequest if none has it.
  [[nodiscard]] Eigen::VectorXd named_state(const std::string& name, Eigen::VectorXd state) const;

  /// True when the SRDF disables collision checking between the two links.
  [[nodiscard]] bool collision_disabled(int link_a, int link_b) const noexcept;
  [[nodiscard]] const std::set<std::pair<int, int>>& disabled_pairs() const noexcept {
    return disabled_;
  }

  /// The arm group of a hand ("left_arm", "right_arm"), its tool link
  /// ("left_tcp", ...) and its hand group ("left_hand", ...): pbd's naming of
  /// the dual-arm platform. Throw PlanningError if the model lacks them.
  [[nodiscard]] const Group& arm(api::Hand h) const;
  [[nodiscard]] int tool_link(api::Hand h) const;
  [[nodiscard]] const Group& hand(api::Hand h) const;
  /// Links that move with the hand's fingers and palm (the palm and every
  /// link below it): the links an object held in that hand may touch.
  [[nodiscard]] std::vector<int> hand_links(api::Hand h) const;

  /// Throws PlanningError kBadState unless `q` has variable_count() finite entries.
  void check_state(const Eigen::VectorXd& q, const std::string& field) const;

 private:
  RobotModel() = default;
  friend class RobotModelBuilder;

  std::string name_;
  std::vector<Link> links_;
  std::vector<Joint> joints_;
  std::vector<int> variable_joint_;
  std::map<std::string, int> link_by_name_, joint_by_name_;
  std::map<std::string, Group> groups_;
  std::vector<EndEffector> end_effectors_;
  // group state name -> (variable, value) pairs
  std::map<std::string, std::vector<std::pair<int, double>>> group_states_;
  std::set<std::pair<int, int>> disabled_;  // (min link, max link)
  Eigen::VectorXd lower_, upper_, max_velocity_, max_acceleration_;
};

}  // namespace pbd::planning
