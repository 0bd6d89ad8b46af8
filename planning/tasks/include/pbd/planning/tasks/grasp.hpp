#pragma once

// Grasp poses for the robot grasp types of Ekvall & Kragic §IV.A.3 (wrap,
// precision, sphere) on the object shapes pbd knows (box, cylinder,
// sphere). A grasp is a pose of the hand's tool frame (the `<side>_tcp`
// link: z out of the palm, y the closing direction) in the object's frame,
// a pre-grasp pose backed off along the approach, and the finger angles
// that close the hand on the object.
//
// Object frames are upright (z up, through the centre of the shape), as
// objects stand on a table. Precision and sphere grasps come from above;
// wrap grasps from the side, the palm against the object.

#include <Eigen/Geometry>
#include <utility>
#include <vector>

#include "pbd/api/hand.hpp"
#include "pbd/planning/robot/geometry.hpp"
#include "pbd/planning/robot/robot_model.hpp"

namespace pbd::planning {

struct GraspOptions {
  double approach_distance = 0.10;  ///< m from pre-grasp to grasp, along the tool z axis
  int angular_steps = 12;           ///< orientations tried about a round object's axis
  double clearance = 0.005;         ///< m between palm and object in a wrap grasp
};

struct GraspCandidate {
  api::RobotGrasp type = api::RobotGrasp::kWrap;
  Eigen::Isometry3d tcp_in_object = Eigen::Isometry3d::Identity();  ///< tool frame at the grasp
  Eigen::Isometry3d pregrasp_in_object =
      Eigen::Isometry3d::Identity();  ///< tool frame before the approach
  /// (state-vector index, rad) of every joint of the hand, closed on the object.
  std::vector<std::pair<int, double>> closed_fingers;
  double width = 0;  ///< m, of the object between thumb and fingers
};

/// Candidate grasps of `type` by `hand` on `shape`, in a fixed order (by
/// angle about the object's axis). Empty when the object does not fit the
/// hand in that grasp (wider than the open hand, or narrower than the
/// closed fingers). Throws PlanningError if the model lacks the hand.
[[nodiscard]] std::vector<GraspCandidate> grasp_candidates(const RobotModel& model, api::Hand hand,
                                                           api::RobotGrasp type, const Shape& shape,
                                                           const GraspOptions& options = {});

/// Hand state `q` with the hand's joints set to `fingers`.
void apply_fingers(const std::vector<std::pair<int, double>>& fingers, Eigen::VectorXd& q);
/// (index, value) pairs opening every joint of `hand` (the SRDF "open" state, else 0).
[[nodiscard]] std::vector<std::pair<int, double>> open_fingers(const RobotModel& model,
                                                               api::Hand hand);

}  // namespace pbd::planning
