#include "pbd/api/hand.hpp"

#include <cmath>

namespace pbd::api {

namespace {
constexpr std::array<std::string_view, kRobotGraspCount> kRobotNames = {"wrap", "precision",
                                                                        "sphere"};
constexpr std::array<std::string_view, kHumanGraspCount> kHumanNames = {
    "large_wrap", "medium_wrap",  "small_wrap",      "thumb_index_pinch",
    "tripod",     "power_sphere", "precision_sphere"};
}  // namespace

Eigen::Matrix3d tracker_rotation(const Eigen::Vector3d& e) {
  const double cp = std::cos(e(0)), sp = std::sin(e(0));
  const double ct = std::cos(e(1)), st = std::sin(e(1));
  const double cg = std::cos(e(2)), sg = std::sin(e(2));
  Eigen::Matrix3d m;
  m << cp * ct, sp * ct, -st,                                    //
      -sp * cg + cp * st * sg, cp * cg + sp * st * sg, ct * sg,  //
      sp * sg + cp * st * cg, -cp * sg + sp * st * cg, ct * cg;
  return m;
}

std::string_view to_string(Gesture g) noexcept {
  static constexpr std::array<std::string_view, kGestureCount> kNames = {
      "power_grasp", "precision_grasp", "pour", "hand_over", "release", "ok_sign"};
  return kNames[static_cast<std::size_t>(g)];
}

std::string_view to_string(Hand h) noexcept { return h == Hand::kLeft ? "left" : "right"; }

std::string_view to_string(RobotGrasp g) noexcept {
  return kRobotNames[static_cast<std::size_t>(g)];
}
std::string_view to_string(HumanGrasp g) noexcept {
  return kHumanNames[static_cast<std::size_t>(g)];
}

std::optional<RobotGrasp> robot_grasp_from_string(std::string_view s) noexcept {
  for (std::size_t i = 0; i < kRobotNames.size(); ++i) {
    if (kRobotNames[i] == s) return static_cast<RobotGrasp>(i);
  }
  return std::nullopt;
}

std::optional<HumanGrasp> human_grasp_from_string(std::string_view s) noexcept {
  for (std::size_t i = 0; i < kHumanNames.size(); ++i) {
    if (kHumanNames[i] == s) return static_cast<HumanGrasp>(i);
  }
  return std::nullopt;
}

}  // namespace pbd::api
