#pragma once

// Hand-related domain types shared by the simulators, the recognisers and
// the task models.

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string_view>

namespace pbd::api {

/// One sample of a Nest-of-Birds-like magnetic tracker on one hand: a
/// reference sensor on the back of the hand and three fingertip sensors.
/// Positions in metres in the tracker's world frame; Euler angles in radians
/// in the convention of Ekvall & Kragic eq. 2 (phi, theta, gamma).
struct TrackerSample {
  double stamp_s = 0;                   ///< seconds since the stream started
  Eigen::Vector3d reference_position;   ///< x_r of the back-of-hand sensor
  Eigen::Vector3d reference_euler;      ///< (phi, theta, gamma) of the back-of-hand sensor
  std::array<Eigen::Vector3d, 3> tips;  ///< thumb, index and little fingertip positions x
};

/// M of Ekvall & Kragic eq. 2 from the Euler angles (phi, theta, gamma) of
/// a tracker sensor, rad: a point p in the sensor's frame is at x_r + M p in
/// the world, so p = M^T (x - x_r) (eq. 1).
[[nodiscard]] Eigen::Matrix3d tracker_rotation(const Eigen::Vector3d& euler);

/// Which hand.
enum class Hand { kLeft = 0, kRight = 1 };
[[nodiscard]] std::string_view to_string(Hand h) noexcept;

/// Joint angles a CyberGlove-like data glove measures, rad, in this order:
/// thumb rotation, thumb MCP, thumb IP; MCP and PIP of index, middle, ring
/// and little finger; abduction thumb-index, index-middle, middle-ring,
/// ring-little; palm arch; wrist flexion; wrist abduction.
inline constexpr int kGloveJoints = 18;

/// One sample of a data glove with a Polhemus-like 6-DOF sensor on the
/// back of the hand. Position in metres and Euler angles (roll, pitch, yaw
/// about x, y, z, applied z-y-x) in radians, both in the tracker's world frame.
/// At zero angles the sensor frame has x to the operator's right, y forward
/// along the forearm towards the fingers, z up out of the back of the hand.
struct GloveSample {
  double stamp_s = 0;                             ///< seconds since the stream started
  Eigen::Matrix<double, kGloveJoints, 1> joints;  ///< rad, order above
  Eigen::Vector3d position;                       ///< hand position, m
  Eigen::Vector3d euler;                          ///< hand orientation (roll, pitch, yaw), rad
};

/// The gestures of Ogawara et al. Table 2 ("Action Symbols").
enum class Gesture {
  kPowerGrasp = 0,
  kPrecisionGrasp = 1,
  kPour = 2,
  kHandOver = 3,
  kRelease = 4,
  kOkSign = 5
};
inline constexpr int kGestureCount = 6;
/// snake_case names: "power_grasp", "precision_grasp", "pour", "hand_over", "release", "ok_sign".
[[nodiscard]] std::string_view to_string(Gesture g) noexcept;

/// Grasp types the robot's three-finger (Barrett-like) hand performs.
enum class RobotGrasp { kWrap = 0, kPrecision = 1, kSphere = 2 };
inline constexpr int kRobotGraspCount = 3;

/// Human grasps of Cutkosky's taxonomy that pbd models.
enum class HumanGrasp {
  kLargeWrap = 0,        ///< power, large diameter
  kMediumWrap = 1,       ///< power, medium wrap
  kSmallWrap = 2,        ///< power, small diameter
  kThumbIndexPinch = 3,  ///< precision, thumb-index finger
  kTripod = 4,           ///< precision, thumb-2 fingers
  kPowerSphere = 5,      ///< power, sphere
  kPrecisionSphere = 6,  ///< precision, sphere
};
inline constexpr int kHumanGraspCount = 7;

/// snake_case names ("wrap", "precision", "sphere"; "large_wrap", ...).
[[nodiscard]] std::string_view to_string(RobotGrasp g) noexcept;
[[nodiscard]] std::string_view to_string(HumanGrasp g) noexcept;
/// Parses a name written by to_string; nullopt for any other text.
[[nodiscard]] std::optional<RobotGrasp> robot_grasp_from_string(std::string_view s) noexcept;
[[nodiscard]] std::optional<HumanGrasp> human_grasp_from_string(std::string_view s) noexcept;

}  // namespace pbd::api
