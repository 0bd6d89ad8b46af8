#include "pbd/planning/tasks/grasp.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>

#include "pbd/planning/error/error.hpp"
#include "pbd/planning/robot/kinematics.hpp"

namespace pbd::planning {
namespace {

// One finger in the plane of the closing direction: its base and segment
// lengths in the tool frame (y, z). Positive angles close every finger
// (towards the palm's centre line), as data/robot/generate.py builds them.
struct Finger {
  std::vector<int> variables;  // base to tip
  std::vector<double> lower, upper;
  double base_x = 0, base_y = 0, base_z = 0;
  std::vector<double> segments;
};

// Radius of a finger's phalanges (data/robot/generate.py), m.
constexpr double kFingerRadius = 0.009;
// Gap kept between a wrap-grasping palm's lower edge and the object's base, m.
constexpr double kWrapBaseClearance = 0.015;

struct HandGeometry {
  std::vector<Finger> fingers;
  double palm_depth = 0;   // tool z of the palm face (negative: behind the tcp)
  double palm_half_x = 0;  // half extent of the palm along tool x (up and down in a wrap grasp), m
};

HandGeometry hand_geometry(const RobotModel& m, api::Hand hand) {
  const Group& g = m.hand(hand);
  const int tcp = m.tool_link(hand);
  const int palm = m.link_index(std::string(api::to_string(hand)) + "_palm");
  const LinkPoses poses = forward_kinematics(
      m, Eigen::VectorXd::Zero(m.variable_count()).cwiseMax(m.lower()).cwiseMin(m.upper()));
  const Eigen::Isometry3d inv = poses[static_cast<std::size_t>(tcp)].inverse();
  HandGeometry h;
  for (const int v : g.variables) {
    const Joint& j = m.variable_joint(v);
    if (j.parent_link != palm) continue;
    Finger f;
    // Follow the chain from the palm to the last link of the finger.
    int link = j.child_link;
    const Joint* cur = &j;
    Eigen::Vector3d prev = (inv * poses[static_cast<std::size_t>(link)]).translation();
    f.base_x = prev.x();
    f.base_y = prev.y();
    f.base_z = prev.z();
    while (cur) {
      f.variables.push_back(cur->variable);
      f.lower.push_back(cur->lower);
      f.upper.push_back(cur->upper);
      const Joint* next = nullptr;
      int tip = -1;
      for (const Joint& c : m.joints())
        if (c.parent_link == link) {
          if (c.variable >= 0)
            next = &c;
          else
            tip = c.child_link;
        }
      const int end = next ? next->child_link : tip;
      const Eigen::Vector3d p = (inv * poses[static_cast<std::size_t>(end)]).translation();
      f.segments.push_back((p - prev).norm());
      prev = p;
      cur = next;
      link = end;
    }
    h.fingers.push_back(std::move(f));
  }
  // The palm face is where the fingers start.
  h.palm_depth = h.fingers.empty() ? 0 : h.fingers.front().base_z;
  for (const auto& g : m.links()[static_cast<std::size_t>(palm)].collision)
    if (g.shape.type == Shape::Type::kBox)
      h.palm_half_x = std::max(h.palm_half_x, g.shape.size.x() / 2);
  return h;
}

// A point of a finger in the tool frame's (y, z) for base angle a and the
// curls of the other joints: the end of its first `segments` segments.
Eigen::Vector2d finger_point(const Finger& f, double a, const std::vector<double>& curl,
                             std::size_t segments) {
  const double side = f.base_y > 0 ? 1 : -1;
  double y = f.base_y, z = f.base_z, angle = 0;
  for (std::size_t k = 0; k < std::min(segments, f.segments.size()); ++k) {
    angle += k == 0 ? a : curl[std::min(k - 1, curl.size() - 1)];
    y -= side * f.segments[k] * std::sin(angle);
    z += f.segments[k] * std::cos(angle);
  }
  return {y, z};
}

// Closes one finger until its contact point (the end of `segments`
// segments) is `half_width` from the centre line; nullopt if it cannot.
// Returns the base angle and the depth (tool z) of the fingertip.
std::optional<std::pair<double, double>> close_finger(const Finger& f, double half_width,
                                                      const std::vector<double>& curl,
                                                      std::size_t segments) {
  double lo = f.lower[0], hi = f.upper[0];
  // Distance of the contact from the centre line on the finger's own side
  // (negative once it crosses): decreases as the finger closes.
  const double side = f.base_y > 0 ? 1 : -1;
  auto reach = [&](double a) { return side * finger_point(f, a, curl, segments).x(); };
  if (reach(lo) < half_width) return std::nullopt;  // the object is wider than the open hand
  // A finger beside the object (or an object thinner than the closed
  // fingers) closes fully without touching it.
  if (reach(hi) > half_width)
    return std::make_pair(hi, finger_point(f, hi, curl, f.segments.size()).y());
  for (int i = 0; i < 50; ++i) {
    const double m = (lo + hi) / 2;
    (reach(m) > half_width ? lo : hi) = m;
  }
  return std::make_pair(lo, finger_point(f, lo, curl, f.segments.size()).y());
}

// Tool frame with z along `approach` and y along `closing` (unit, orthogonal).
Eigen::Isometry3d frame(const Eigen::Vector3d& position, const Eigen::Vector3d& approach,
                        const Eigen::Vector3d& closing) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear().col(2) = approach.normalized();
  t.linear().col(1) = closing.normalized();
  t.linear().col(0) = t.linear().col(1).cross(t.linear().col(2));
  t.translation() = position;
  return t;
}

// Curls of the middle and distal joints per grasp type: precision uses
// nearly straight fingers (fingertips), wrap curls them round the object.
std::vector<double> curls(api::RobotGrasp type) {
  switch (type) {
    case api::RobotGrasp::kPrecision:
      return {0.15, 0.15};
    case api::RobotGrasp::kWrap:
      return {0.7, 0.5};
    case api::RobotGrasp::kSphere:
      return {0.4, 0.3};
  }
  return {};
}

// Half the extent of `shape` along the horizontal direction d (m).
double half_extent(const Shape& shape, const Eigen::Vector3d& d) {
  if (shape.type != Shape::Type::kBox) return shape.half_extents().x();
  return std::abs(d.x()) * shape.size.x() / 2 + std::abs(d.y()) * shape.size.y() / 2;
}

// The width of the object between the fingers (along `closing`) and the
// height (object frame z) at which the fingertips hold it, m.
std::pair<double, double> width_and_height(const Shape& shape, api::RobotGrasp type,
                                           const Eigen::Vector3d& closing) {
  const double top = shape.half_extents().z();
  double width = 2 * half_extent(shape, closing), contact_z = 0;
  if (shape.type == Shape::Type::kSphere) {
    const double r = shape.size.x();
    // Precision pinches high on the ball, sphere grasps near its equator.
    contact_z = type == api::RobotGrasp::kPrecision ? 0.6 * r
                : type == api::RobotGrasp::kSphere  ? 0.25 * r
                                                    : 0;
    width = 2 * std::sqrt(r * r - contact_z * contact_z);
  } else if (type == api::RobotGrasp::kPrecision) {
    contact_z = top - std::min(0.015, top);
  } else if (type == api::RobotGrasp::kSphere) {
    contact_z = top - std::min(0.04, top);
  }
  return {width, contact_z};
}

// Closes every finger of `h` on an object `c.width` wide (round: a
// cylinder or sphere) into c.closed_fingers; the depth (tool z) of the
// deepest fingertip, or nullopt when a finger cannot reach its contact.
std::optional<double> close_hand(const HandGeometry& h, api::RobotGrasp type, bool round,
                                 const std::vector<double>& curl, GraspCandidate& c) {
  const double width = c.width;
  double tip_depth = 0;
  for (const Finger& f : h.fingers) {
    // Off the closing line (index and ring beside the middle finger), a
    // round object is narrower: the finger meets it at sqrt(R^2 - x^2).
    const double half =
        round ? std::sqrt(std::max(width * width / 4 - f.base_x * f.base_x, 0.0)) : width / 2;
    // Precision and sphere grasps hold the object between the fingertips;
    // a wrap lays the first phalanx along its side and curls the rest round it.
    const auto closed = type == api::RobotGrasp::kWrap
                            ? close_finger(f, half + kFingerRadius, curl, 1)
                            : close_finger(f, half, curl, f.segments.size());
    if (!closed) return std::nullopt;
    tip_depth = std::max(tip_depth, closed->second);
    c.closed_fingers.emplace_back(f.variables[0], closed->first);
    for (std::size_t j = 1; j < f.variables.size(); ++j)
      c.closed_fingers.emplace_back(
          f.variables[j],
          std::clamp(curl[std::min(j - 1, curl.size() - 1)], f.lower[j], f.upper[j]));
  }
  return tip_depth;
}

// Where the tool centre point goes in the object frame.
Eigen::Vector3d grasp_position(const HandGeometry& h, const Shape& shape, api::RobotGrasp type,
                               const Eigen::Vector3d& approach, double contact_z, double tip_depth,
                               const GraspOptions& o) {
  if (type != api::RobotGrasp::kWrap) {
    // Fingertips at the contact height.
    return Eigen::Vector3d(0, 0, contact_z) - approach * tip_depth;
  }
  // Palm face against the object's side at mid-height, or higher on a
  // short object so that the palm's lower edge stays above its base
  // (the table), up to just below its top.
  // (Not a sphere: its side is vertical only at the equator.)
  const double top = shape.half_extents().z();
  const double lift = shape.type == Shape::Type::kSphere
                          ? 0.0
                          : std::clamp(h.palm_half_x + kWrapBaseClearance - top, 0.0,
                                       std::max(0.0, top - kFingerRadius));
  return -approach * (h.palm_depth + half_extent(shape, approach) + o.clearance) +
         Eigen::Vector3d(0, 0, lift);
}

}  // namespace

std::vector<GraspCandidate> grasp_candidates(const RobotModel& m, api::Hand hand,
                                             api::RobotGrasp type, const Shape& shape,
                                             const GraspOptions& o) {
  const HandGeometry h = hand_geometry(m, hand);
  const bool round = shape.type != Shape::Type::kBox;
  const int steps = round ? std::max(1, o.angular_steps) : 4;
  const std::vector<double> curl = curls(type);
  std::vector<GraspCandidate> out;
  for (int k = 0; k < steps; ++k) {
    const double psi = 2 * std::numbers::pi * k / steps;
    const Eigen::Vector3d dir(std::cos(psi), std::sin(psi), 0);
    Eigen::Vector3d approach, closing;
    if (type == api::RobotGrasp::kWrap) {
      approach = dir;  // from the side, towards the axis
      closing = Eigen::Vector3d(-dir.y(), dir.x(), 0);
    } else {
      approach = -Eigen::Vector3d::UnitZ();  // from above
      closing = dir;
    }
    const auto [width, contact_z] = width_and_height(shape, type, closing);
    GraspCandidate c;
    c.type = type;
    c.width = width;
    const auto tip_depth = close_hand(h, type, round, curl, c);
    if (!tip_depth) continue;
    c.tcp_in_object = frame(grasp_position(h, shape, type, approach, contact_z, *tip_depth, o),
                            approach, closing);
    c.pregrasp_in_object = c.tcp_in_object * Eigen::Translation3d(0, 0, -o.approach_distance);
    out.push_back(std::move(c));
  }
  return out;
}

void apply_fingers(const std::vector<std::pair<int, double>>& fingers, Eigen::VectorXd& q) {
  for (const auto& [v, value] : fingers) q[v] = value;
}

std::vector<std::pair<int, double>> open_fingers(const RobotModel& model, api::Hand hand) {
  Eigen::VectorXd q =
      Eigen::VectorXd::Zero(model.variable_count()).cwiseMax(model.lower()).cwiseMin(model.upper());
  try {
    q = model.named_state("open", q);
  } catch (const PlanningError&) {
    // no "open" state: zeros
  }
  std::vector<std::pair<int, double>> out;
  for (const int v : model.hand(hand).variables) out.emplace_back(v, q[v]);
  return out;
}

}  // namespace pbd::planning
