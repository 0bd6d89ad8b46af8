#include <gtest/gtest.h>

#include "pbd/planning/robot/kinematics.hpp"
#include "pbd/planning/tasks/grasp.hpp"
#include "robot_fixture.hpp"

namespace pbd::planning {
namespace {

using api::Hand;
using api::RobotGrasp;
using test::robot;

// Signed distance of a point (object frame) to the shape's surface.
double surface_distance(const Shape& s, const Eigen::Vector3d& p) {
  switch (s.type) {
    case Shape::Type::kSphere:
      return p.norm() - s.size.x();
    case Shape::Type::kCylinder: {
      const double radial = std::hypot(p.x(), p.y()) - s.size.x(),
                   axial = std::abs(p.z()) - s.size.y() / 2;
      return radial > 0 && axial > 0 ? std::hypot(radial, axial) : std::max(radial, axial);
    }
    case Shape::Type::kBox: {
      const Eigen::Vector3d d = p.cwiseAbs() - s.size / 2;
      return d.cwiseMax(0).norm() + std::min(d.maxCoeff(), 0.0);
    }
  }
  return 0;
}

// Fingertips and palm centre in the object frame for a grasp.
struct HandPoints {
  std::vector<Eigen::Vector3d> tips;
  Eigen::Vector3d palm_face;
};
HandPoints hand_points(const RobotModel& m, Hand h, const GraspCandidate& c) {
  Eigen::VectorXd q = m.default_state();
  apply_fingers(c.closed_fingers, q);
  const LinkPoses p = forward_kinematics(m, q);
  const Eigen::Isometry3d to_object =
      c.tcp_in_object * p[static_cast<std::size_t>(m.tool_link(h))].inverse();
  HandPoints out;
  for (std::size_t l = 0; l < m.links().size(); ++l) {
    const std::string& n = m.links()[l].name;
    if (n.rfind(std::string(api::to_string(h)) + "_", 0) == 0 && n.size() > 4 &&
        n.substr(n.size() - 4) == "_tip")
      out.tips.push_back(to_object * p[l].translation());
  }
  const Eigen::Isometry3d palm =
      p[static_cast<std::size_t>(m.link_index(std::string(api::to_string(h)) + "_palm"))];
  out.palm_face = to_object * (palm * Eigen::Vector3d(0, 0, 0.05));
  return out;
}

TEST(Grasp, EveryTypeOnEveryShape) {
  const RobotModel& m = robot();
  const Shape shapes[] = {Shape::box(0.06, 0.08, 0.12), Shape::cylinder(0.03, 0.12),
                          Shape::sphere(0.035)};
  for (const Hand h : {Hand::kLeft, Hand::kRight}) {
    for (const Shape& s : shapes) {
      for (const RobotGrasp g : {RobotGrasp::kWrap, RobotGrasp::kPrecision, RobotGrasp::kSphere}) {
        const auto cs = grasp_candidates(m, h, g, s);
        ASSERT_FALSE(cs.empty()) << to_string(g) << " on " << to_string(s.type);
        for (const auto& c : cs) {
          EXPECT_EQ(c.type, g);
          const Eigen::Matrix3d R = c.tcp_in_object.linear();
          EXPECT_TRUE((R.transpose() * R).isIdentity(1e-9));
          EXPECT_NEAR(R.determinant(), 1, 1e-9);
          const Eigen::Vector3d approach = R.col(2);
          if (g == RobotGrasp::kWrap) {
            EXPECT_NEAR(approach.z(), 0, 1e-9);  // from the side
          } else {
            EXPECT_NEAR(approach.z(), -1, 1e-9);  // from above
          }
          // Pre-grasp backs off along the approach, outside the object.
          EXPECT_TRUE((c.tcp_in_object.translation() - c.pregrasp_in_object.translation())
                          .isApprox(approach * 0.10, 1e-9));
          EXPECT_GT(surface_distance(s, c.pregrasp_in_object.translation()), 0.02);
          EXPECT_EQ(c.closed_fingers.size(), m.hand(h).variables.size());
          for (const auto& [v, value] : c.closed_fingers) {
            EXPECT_GE(value, m.lower()[v]);
            EXPECT_LE(value, m.upper()[v]);
          }
          const HandPoints hp = hand_points(m, h, c);
          ASSERT_EQ(hp.tips.size(), h == Hand::kRight ? 4u : 3u);
          if (g == RobotGrasp::kWrap) {
            // Palm against the object.
            EXPECT_NEAR(surface_distance(s, hp.palm_face), 0.005, 0.002) << to_string(s.type);
          } else {
            // The thumb and at least one finger on the surface; no fingertip
            // inside the object (fingers beside a round object close past it).
            int touching = 0;
            for (const auto& t : hp.tips) {
              EXPECT_GT(surface_distance(s, t), -0.003)
                  << to_string(g) << " on " << to_string(s.type) << " tip " << t.transpose();
              touching += std::abs(surface_distance(s, t)) < 0.003 ? 1 : 0;
            }
            EXPECT_GE(touching, 2) << to_string(g) << " on " << to_string(s.type);
          }
        }
      }
    }
  }
}

TEST(Grasp, AWrapOfAShortObjectKeepsThePalmAboveItsBase) {
  // The catalogue's cup: 9.5 cm high. At mid-height the 10 cm palm would
  // reach below the cup's base, into the table it stands on.
  const RobotModel& m = robot();
  const Shape cup = Shape::cylinder(0.04, 0.095);
  for (const Hand h : {Hand::kLeft, Hand::kRight}) {
    const auto cs = grasp_candidates(m, h, RobotGrasp::kWrap, cup);
    ASSERT_FALSE(cs.empty());
    Eigen::VectorXd q = m.default_state();
    const LinkPoses p = forward_kinematics(m, q);
    const int palm = m.link_index(std::string(api::to_string(h)) + "_palm");
    for (const auto& c : cs) {
      // Lowest corner of the palm box in the object frame.
      const Eigen::Isometry3d palm_in_object =
          c.tcp_in_object * p[static_cast<std::size_t>(m.tool_link(h))].inverse() *
          p[static_cast<std::size_t>(palm)];
      const auto& g = m.links()[static_cast<std::size_t>(palm)].collision.front();
      double lowest = INFINITY;
      for (int corner = 0; corner < 8; ++corner) {
        const Eigen::Vector3d local((corner & 1 ? 0.5 : -0.5) * g.shape.size.x(),
                                    (corner & 2 ? 0.5 : -0.5) * g.shape.size.y(),
                                    (corner & 4 ? 0.5 : -0.5) * g.shape.size.z());
        lowest = std::min(lowest, (palm_in_object * g.origin * local).z());
      }
      EXPECT_GT(lowest, -0.095 / 2 + 0.01) << "palm below the base";
      // Still a grasp of the side, below the top.
      EXPECT_LT(c.tcp_in_object.translation().z(), 0.095 / 2);
    }
  }
}

TEST(Grasp, RoundObjectsGetOneGraspPerStepBoxesFour) {
  const RobotModel& m = robot();
  EXPECT_EQ(grasp_candidates(m, Hand::kRight, RobotGrasp::kWrap, Shape::cylinder(0.03, 0.1)).size(),
            12u);
  GraspOptions o;
  o.angular_steps = 8;
  EXPECT_EQ(
      grasp_candidates(m, Hand::kRight, RobotGrasp::kPrecision, Shape::sphere(0.03), o).size(), 8u);
  EXPECT_EQ(
      grasp_candidates(m, Hand::kRight, RobotGrasp::kPrecision, Shape::box(0.05, 0.05, 0.1)).size(),
      4u);
}

TEST(Grasp, ObjectsTooWideForTheHandHaveNoGrasp) {
  const RobotModel& m = robot();
  EXPECT_TRUE(
      grasp_candidates(m, Hand::kLeft, RobotGrasp::kPrecision, Shape::cylinder(0.2, 0.1)).empty());
  // A box too wide one way is grasped across its narrow side only.
  const auto cs =
      grasp_candidates(m, Hand::kLeft, RobotGrasp::kPrecision, Shape::box(0.05, 0.4, 0.1));
  ASSERT_EQ(cs.size(), 2u);
  for (const auto& c : cs) EXPECT_NEAR(c.width, 0.05, 1e-9);
}

}  // namespace
}  // namespace pbd::planning
