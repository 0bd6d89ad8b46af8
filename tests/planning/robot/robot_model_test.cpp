#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "pbd/planning/error/error.hpp"
#include "robot_fixture.hpp"

namespace pbd::planning {
namespace {

using test::robot;
using test::robot_file;

constexpr double kDeg = std::numbers::pi / 180;

TEST(RobotModel, LoadsThePlatform) {
  const RobotModel& m = robot();
  EXPECT_EQ(m.name(), "pbd_dual_pa10");
  // 2 x 7 arm joints, 4 x 3 + 3 x 3 finger joints, pan and tilt.
  EXPECT_EQ(m.variable_count(), 14 + 12 + 9 + 2);
  for (const char* g : {"left_arm", "right_arm", "both_arms", "left_hand", "right_hand", "head"})
    EXPECT_TRUE(m.has_group(g)) << g;
  EXPECT_EQ(m.group("left_arm").variables.size(), 7u);
  EXPECT_EQ(m.group("right_arm").variables.size(), 7u);
  EXPECT_EQ(m.group("both_arms").variables.size(), 14u);
  EXPECT_EQ(m.group("right_hand").variables.size(), 12u);
  EXPECT_EQ(m.group("left_hand").variables.size(), 9u);
  EXPECT_EQ(m.links()[static_cast<std::size_t>(m.group("right_arm").tip_link)].name, "right_tcp");
  EXPECT_EQ(m.end_effectors().size(), 2u);
  EXPECT_NO_THROW((void)m.link_index("stereo_optical_frame"));
  EXPECT_NO_THROW((void)m.link_index("stereo_left_optical_frame"));
  EXPECT_FALSE(m.disabled_pairs().empty());
  // Every link with geometry is a primitive; links are ordered parents first.
  for (std::size_t l = 1; l < m.links().size(); ++l) {
    const Joint& j = m.joints()[static_cast<std::size_t>(m.links()[l].parent_joint)];
    EXPECT_LT(j.parent_link, static_cast<int>(l));
  }
}

TEST(RobotModel, Pa10FiguresAndLimits) {
  const RobotModel& m = robot();
  const double limits[] = {177, 94, 174, 137, 255, 165, 255};
  const char* names[] = {"s1", "s2", "s3", "e1", "e2", "w1", "w2"};
  for (const char* side : {"left", "right"}) {
    for (int i = 0; i < 7; ++i) {
      const Joint& j =
          m.joints()[static_cast<std::size_t>(m.joint_index(std::string(side) + "_" + names[i]))];
      EXPECT_NEAR(j.upper, limits[i] * kDeg, 1e-6) << j.name;
      EXPECT_NEAR(j.lower, -limits[i] * kDeg, 1e-6) << j.name;
      EXPECT_GT(j.max_velocity, 0);
      EXPECT_GT(j.max_acceleration, 0);
    }
    auto z = [&](const char* joint) {
      return m.joints()[static_cast<std::size_t>(m.joint_index(std::string(side) + "_" + joint))]
          .origin.translation()
          .z();
    };
    EXPECT_NEAR(z("s2"), 0.317, 1e-9);           // base to shoulder
    EXPECT_NEAR(z("e1"), 0.45, 1e-9);            // upper arm
    EXPECT_NEAR(z("w1"), 0.48, 1e-9);            // forearm
    EXPECT_NEAR(z("flange_joint"), 0.07, 1e-9);  // wrist to flange
  }
}

TEST(RobotModel, DefaultStateIsHomeWithinLimits) {
  const RobotModel& m = robot();
  const Eigen::VectorXd q = m.default_state();
  ASSERT_EQ(q.size(), m.variable_count());
  EXPECT_TRUE((q.array() >= m.lower().array()).all());
  EXPECT_TRUE((q.array() <= m.upper().array()).all());
  EXPECT_NE(q[m.group("left_arm").variables[3]], 0.0);  // home applied
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

void expect_kind(ErrorKind kind, const std::string& urdf, const std::string& srdf,
                 const std::string& mention) {
  try {
    (void)RobotModel::from_xml(urdf, srdf);
    ADD_FAILURE() << "no error, expected " << to_string(kind);
  } catch (const PlanningError& e) {
    EXPECT_EQ(e.kind(), kind) << e.what();
    EXPECT_NE(std::string(e.what()).find(mention), std::string::npos) << e.what();
  }
}

TEST(RobotModel, MissingLinkInUrdf) {
  const std::string urdf = replace(robot_file("pbd_dual_pa10.urdf"), "<link name=\"left_link4\">",
                                   "<link name=\"left_link4_renamed\">");
  expect_kind(ErrorKind::kMissingLink, urdf, robot_file("pbd_dual_pa10.srdf"), "left_link4");
}

TEST(RobotModel, MissingJointReferredToBySrdf) {
  const std::string srdf =
      replace(robot_file("pbd_dual_pa10.srdf"), "<joint name=\"right_index_j2\"/>",
              "<joint name=\"right_index_j9\"/>");
  expect_kind(ErrorKind::kMissingJoint, robot_file("pbd_dual_pa10.urdf"), srdf, "right_index_j9");
}

TEST(RobotModel, MissingLinkReferredToBySrdf) {
  const std::string srdf =
      replace(robot_file("pbd_dual_pa10.srdf"), "tip_link=\"left_tcp\"", "tip_link=\"left_tool\"");
  expect_kind(ErrorKind::kMissingLink, robot_file("pbd_dual_pa10.urdf"), srdf, "left_tool");
}

TEST(RobotModel, MissingSubgroup) {
  const std::string srdf = replace(robot_file("pbd_dual_pa10.srdf"), "<group name=\"right_arm\"/>",
                                   "<group name=\"right_arms\"/>");
  expect_kind(ErrorKind::kMissingGroup, robot_file("pbd_dual_pa10.urdf"), srdf, "right_arms");
}

TEST(RobotModel, BadFiles) {
  expect_kind(ErrorKind::kRobotFile, "<robot", robot_file("pbd_dual_pa10.srdf"), "well-formed");
  expect_kind(ErrorKind::kRobotFile,
              "<robot name=\"x\"><link name=\"a\"><collision><geometry><mesh "
              "filename=\"m.stl\"/></geometry></collision></link></robot>",
              "<robot name=\"x\"/>", "primitives");
  EXPECT_THROW((void)RobotModel::load("/nonexistent.urdf", "/nonexistent.srdf"), PlanningError);
  EXPECT_THROW((void)robot().group("torso_arm"), PlanningError);
  EXPECT_THROW((void)robot().link_index("nose"), PlanningError);
  EXPECT_THROW(robot().check_state(Eigen::VectorXd::Zero(3), "q"), PlanningError);
}

}  // namespace
}  // namespace pbd::planning
