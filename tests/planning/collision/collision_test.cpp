#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "pbd/planning/collision/collision.hpp"
#include "pbd/planning/error/error.hpp"
#include "pbd/planning/robot/kinematics.hpp"
#include "reference_checker.hpp"
#include "robot_fixture.hpp"
#include "scene_fixture.hpp"

namespace pbd::planning {
namespace {

using api::Hand;
using test::robot;

bool mentions(const std::vector<Contact>& cs, const std::string& what) {
  for (const auto& c : cs)
    if (c.first == what || c.second == what) return true;
  return false;
}

Eigen::VectorXd random_arms(const RobotModel& m, const Eigen::VectorXd& base,
                            const std::vector<int>& vars, std::mt19937_64& rng) {
  Eigen::VectorXd q = base;
  for (const int v : vars)
    q[v] = std::uniform_real_distribution<double>(m.lower()[v], m.upper()[v])(rng);
  return q;
}

// The table scene with a 10 cm can held by `hand`, its centre 6 cm out
// from the tool along the tool's z axis.
Scene table_with_held_can(const RobotModel& m, Hand hand) {
  Scene scene = test::table_scene();
  scene.add_object({"can", Shape::cylinder(0.03, 0.10), Eigen::Isometry3d::Identity()});
  Eigen::Isometry3d grip = Eigen::Isometry3d::Identity();
  grip.translation() = Eigen::Vector3d(0, 0, 0.06);
  scene.attach("can", m.tool_link(hand), grip.inverse(), m.hand_links(hand));
  return scene;
}

// The right tcp at `p` pointing down, by IK from home.
Eigen::VectorXd right_hand_at(const Eigen::Vector3d& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  t.translation() = p;
  const auto r = solve_ik(robot(), robot().arm(Hand::kRight), t, robot().default_state());
  EXPECT_TRUE(r) << r.error().message;
  return r ? r.value() : robot().default_state();
}

TEST(Collision, HomeIsFreeOfCollision) {
  const Scene scene = test::table_scene();
  CollisionChecker fast(robot(), scene);
  reference::CollisionChecker plain(robot(), scene);
  const auto cs = fast.contacts(robot().default_state());
  for (const auto& c : cs) ADD_FAILURE() << to_string(c);
  EXPECT_FALSE(plain.in_collision(robot().default_state()));
}

// The culling checker against plain FCL on random states of both arms and
// the hands, with the table, objects, an attached object and the octomap.
TEST(Collision, AgreesWithPlainFcl) {
  const RobotModel& m = robot();
  Scene scene = test::table_scene();
  scene.set_octomap(test::table_octomap(scene, Eigen::Vector3d(0.85, 0, 0.80)));
  Eigen::Isometry3d held = Eigen::Isometry3d::Identity();
  held.translation() = Eigen::Vector3d(0, 0, 0.05);
  scene.add_object({"held", Shape::sphere(0.03), Eigen::Isometry3d::Identity()});
  scene.attach("held", m.tool_link(Hand::kLeft), held.inverse(), m.hand_links(Hand::kLeft));
  CollisionChecker fast(m, scene);
  reference::CollisionChecker plain(m, scene);
  std::mt19937_64 rng(5);
  int hits = 0;
  const int n = 3000;
  for (int i = 0; i < n; ++i) {
    // One arm anywhere, the other at home; fingers part closed.
    const Hand h = i % 2 ? Hand::kLeft : Hand::kRight;
    Eigen::VectorXd q = random_arms(m, m.default_state(), m.arm(h).variables, rng);
    for (const int v : m.hand(h).variables)
      q[v] = std::uniform_real_distribution<double>(0, 0.5)(rng);
    const bool a = fast.in_collision(q), b = plain.in_collision(q);
    ASSERT_EQ(a, b) << "state " << i;
    hits += a ? 1 : 0;
  }
  EXPECT_GT(hits, n / 10);
  EXPECT_LT(hits, n * 9 / 10);
}

// One robot part (built once, as a planner keeps it) serves checkers for
// different scenes, one after the other and side by side: each agrees with
// plain FCL on its own scene, and none sees the other's objects.
TEST(Collision, OneRobotPartServesManyScenes) {
  const RobotModel& m = robot();
  const RobotCollisionModel part(m);
  const Scene held = table_with_held_can(m, Hand::kRight);
  Scene walled = test::table_scene();
  walled.add_object({"wall", Shape::box(0.40, 0.02, 0.40),
                     Eigen::Isometry3d(Eigen::Translation3d(0.6, -0.16, 0.952))});
  CollisionChecker a(part, held), b(part, walled);
  reference::CollisionChecker plain_a(m, held), plain_b(m, walled);
  std::mt19937_64 rng(23);
  int differ = 0;
  for (int i = 0; i < 1500; ++i) {
    const Eigen::VectorXd q = random_arms(m, m.default_state(), m.arm(Hand::kRight).variables, rng);
    const bool in_a = a.in_collision(q), in_b = b.in_collision(q);
    ASSERT_EQ(in_a, plain_a.in_collision(q)) << "state " << i;
    ASSERT_EQ(in_b, plain_b.in_collision(q)) << "state " << i;
    differ += in_a != in_b ? 1 : 0;
  }
  EXPECT_GT(differ, 0);  // the scenes' own objects count, each in its own checker
}

// Lines through free states along random joint rates, checked by plain
// FCL (either way, 240 points out to three times the stretch), for the
// tests of time_to_contact below.
struct Lines {
  int measured = 0, near = 0,
      tight = 0;  // lines; stretches under the cap; of those, with a contact within 3x
  double closest = std::numeric_limits<double>::infinity();  // first contact / stretch
};
// `draw()` gives a state; free ones are measured with random rates of
// `vars`: no contact may lie within the stretch.
template <class Draw>
void check_lines(CollisionChecker& fast, reference::CollisionChecker& plain,
                 const std::vector<int>& vars, int n, std::mt19937_64& rng, Draw&& draw,
                 Lines& out) {
  std::uniform_real_distribution<double> unit(-1, 1);
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXd q = draw();
    if (plain.in_collision(q)) continue;
    Eigen::VectorXd rate = Eigen::VectorXd::Zero(q.size());
    for (const int v : vars) rate[v] = unit(rng);
    const double t = fast.time_to_contact(q, rate, 1.0);
    if (t <= 0) continue;
    ++out.measured;
    out.near += t < 1.0 ? 1 : 0;
    bool hit = false;
    for (int k = 1; k <= 240 && !hit; ++k) {
      const double s = 3 * t * k / 240;
      for (const double way : {1.0, -1.0}) {
        const bool in = plain.in_collision(q + way * s * rate);
        if (s <= t) {
          ASSERT_FALSE(in) << "state " << i << ": contact at " << way * s << " of a stretch of "
                           << t;
        }
        if (in && t < 1.0) {
          hit = true;
          out.closest = std::min(out.closest, s / t);
        }
      }
    }
    out.tight += hit ? 1 : 0;
  }
}

// time_to_contact is what certified motions step by: along the line
// through a free state along the joint rates (either way), plain FCL finds
// no contact anywhere within the stretch it gives, on random states of the
// restricted right arm (a held can, the table, objects). The test can
// tell a bound too loose: on some lines FCL finds a contact within three
// times the stretch, so a bound three times larger (tried: the line bound
// of time_to_contact tripled, against fixed bodies and between moving
// ones) fails it.
TEST(Collision, TimeToContactIsALowerBound) {
  const RobotModel& m = robot();
  const Scene scene = table_with_held_can(m, Hand::kRight);
  const std::vector<int>& vars = m.arm(Hand::kRight).variables;
  CollisionChecker fast(m, scene);
  fast.restrict_to(vars, m.default_state());
  reference::CollisionChecker plain(m, scene);
  std::mt19937_64 rng(29);
  Lines l;
  check_lines(
      fast, plain, vars, 400, rng, [&] { return random_arms(m, m.default_state(), vars, rng); }, l);
  std::printf(
      "time_to_contact: %d lines measured, %d end at a body, %d of them at a contact FCL finds "
      "within three times the stretch (nearest at %.2f x)\n",
      l.measured, l.near, l.tight, l.closest);
  EXPECT_GT(l.measured, 100);
  EXPECT_GT(l.near, 50);  // most stretches end at a body, not at the cap
  EXPECT_GT(l.tight, 0);
}

// The same for pairs of bodies on two chains: both arms restricted, the
// palms 14 cm apart as for a hand-over (random joint offsets of up to
// 0.15 rad from there), no scene, so that what ends a stretch is mostly
// one arm against the other (each moved by joints the other does not
// share: the bound adds both arms' motion). A bound three times larger
// fails it, and so does one that counts only one of the two arms (tried:
// both; the one-arm test above fails the second too).
TEST(Collision, TimeToContactIsALowerBoundBetweenTwoArms) {
  const RobotModel& m = robot();
  const Scene scene;
  std::vector<int> vars = m.arm(Hand::kRight).variables;
  for (const int v : m.arm(Hand::kLeft).variables) vars.push_back(v);
  auto hand_at = [&](Hand h, const Eigen::Vector3d& p, const Eigen::Matrix3d& R,
                     const Eigen::VectorXd& seed) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = R;
    t.translation() = p;
    const auto r = solve_ik(m, m.arm(h), t, seed);
    EXPECT_TRUE(r) << r.error().message;
    return r ? r.value() : seed;
  };
  const Eigen::Matrix3d to_left = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, 1, 0, -1, 0).finished();
  const Eigen::Matrix3d to_right = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, -1, 0, 1, 0).finished();
  Eigen::VectorXd meet = hand_at(Hand::kRight, {0.62, -0.07, 1.05}, to_left, m.default_state());
  meet = hand_at(Hand::kLeft, {0.62, 0.07, 1.05}, to_right, meet);
  CollisionChecker fast(m, scene);
  fast.restrict_to(vars, meet);
  reference::CollisionChecker plain(m, scene);
  std::mt19937_64 rng(37);
  std::uniform_real_distribution<double> unit(-1, 1);
  Lines l;
  check_lines(
      fast, plain, vars, 400, rng,
      [&] {
        Eigen::VectorXd q = meet;
        for (const int v : vars)
          q[v] = std::clamp(q[v] + 0.15 * unit(rng), m.lower()[v], m.upper()[v]);
        return q;
      },
      l);
  std::printf(
      "time_to_contact, two arms: %d lines measured, %d end at a body, %d of them at a contact FCL "
      "finds within three times the stretch (nearest at %.2f x)\n",
      l.measured, l.near, l.tight, l.closest);
  EXPECT_GT(l.measured, 100);
  EXPECT_GT(l.near, 50);
  EXPECT_GT(l.tight, 0);
}

// The sphere model is conservative: a state its spheres call free is free
// for plain FCL, on random states of both arms and hands with the table,
// objects and a held can. How often the spheres cannot tell a free state
// (their overhang) is printed: it is what FCL is still asked about.
TEST(Collision, SphereModelIsConservative) {
  const RobotModel& m = robot();
  const Scene scene = table_with_held_can(m, Hand::kLeft);
  CollisionChecker fast(m, scene);
  reference::CollisionChecker plain(m, scene);
  std::mt19937_64 rng(17);
  int free = 0, proved = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const Hand h = i % 2 ? Hand::kLeft : Hand::kRight;
    Eigen::VectorXd q = random_arms(m, m.default_state(), m.arm(h).variables, rng);
    for (const int v : m.hand(h).variables)
      q[v] = std::uniform_real_distribution<double>(0, 0.5)(rng);
    const bool spheres_free = fast.sphere_clearance(q) > 0, fcl_free = !plain.in_collision(q);
    ASSERT_TRUE(!spheres_free || fcl_free) << "state " << i << ": the spheres miss a contact";
    free += fcl_free ? 1 : 0;
    proved += spheres_free ? 1 : 0;
  }
  std::printf(
      "sphere model: %d of %d states free by FCL, %d of them (%.1f %%) proved free by the spheres "
      "alone\n",
      free, n, proved, 100.0 * proved / std::max(1, free));
  EXPECT_GT(free, n / 10);
  EXPECT_GT(proved, free / 2);  // the model settles most free states without FCL
}

// Every point of every link's collision primitive lies in its spheres: a
// speck of an object anywhere inside a link is seen by the sphere model.
TEST(Collision, SpheresCoverEveryPrimitive) {
  const RobotModel& m = robot();
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> unit(-1, 1);
  const Eigen::VectorXd q = m.default_state();
  const LinkPoses poses = forward_kinematics(m, q);
  int looked = 0;
  for (std::size_t l = 0; l < m.links().size(); ++l)
    for (const auto& g : m.links()[l].collision)
      for (int k = 0; k < 40; ++k) {
        // A point inside the shape, often on its boundary (corners and rims
        // are where spheres overhang least).
        Eigen::Vector3d p = g.shape.half_extents();
        for (int i = 0; i < 3; ++i) p[i] *= k % 4 == 0 ? (unit(rng) < 0 ? -1 : 1) : unit(rng);
        if (g.shape.type != Shape::Type::kBox) {
          const double r = g.shape.size.x(), a = std::atan2(p.y(), p.x());
          const double rho = k % 4 == 0 ? r : r * std::sqrt(std::abs(unit(rng)));
          p.x() = rho * std::cos(a);
          p.y() = rho * std::sin(a);
          if (g.shape.type == Shape::Type::kSphere) p = p.normalized() * rho;
        }
        Scene scene;
        Eigen::Isometry3d at = Eigen::Isometry3d::Identity();
        at.translation() = poses[l] * g.origin * (p * (1 - 1e-6));
        scene.add_object({"speck", Shape::sphere(1e-5), at});
        CollisionChecker c(m, scene);
        // Only pairs the model checks: the speck against moving links.
        if (reference::CollisionChecker(m, scene).in_collision(q)) {
          ++looked;
          EXPECT_LE(c.sphere_clearance(q), 0)
              << m.links()[l].name << " " << to_string(g.shape.type) << " point " << p.transpose();
        }
      }
  EXPECT_GT(looked, 500);
}

TEST(Collision, RestrictedCheckerAgreesWithTheFullOne) {
  const RobotModel& m = robot();
  const Scene scene = test::table_scene();
  CollisionChecker full(m, scene), arm(m, scene);
  const std::vector<int>& vars = m.arm(Hand::kRight).variables;
  EXPECT_TRUE(arm.restrict_to(vars, m.default_state()).empty());
  const std::size_t restricting = arm.narrow_phase_calls();  // its check of the dropped pairs
  std::mt19937_64 rng(9);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::VectorXd q = random_arms(m, m.default_state(), vars, rng);
    const bool a = arm.in_collision(q);
    ASSERT_EQ(a, full.in_collision(q)) << "state " << i;
    hits += a ? 1 : 0;
  }
  EXPECT_GT(hits, 100);
  // Pairs the arm cannot change are the same in both: the restricted
  // checker drops them unmeasured, and the full one separates them by
  // their spheres, so neither calls FCL more than the other.
  EXPECT_EQ(arm.narrow_phase_calls() - restricting, full.narrow_phase_calls());
}

// restrict_to() names the contacts at its state among the pairs it drops
// (the other arm, the torso, the table; links moved rigidly together), so
// that with the restricted checker's own contacts it is the full check.
TEST(Collision, RestrictingReportsTheContactsItDrops) {
  const RobotModel& m = robot();
  const Scene scene = test::table_scene();
  CollisionChecker full(m, scene);
  const std::vector<int>& right = m.arm(Hand::kRight).variables;
  std::vector<int> both = right;
  for (const int v : m.arm(Hand::kLeft).variables) both.push_back(v);
  std::mt19937_64 rng(31);
  int hits = 0, dropped_only = 0;
  for (int i = 0; i < 300; ++i) {
    const Eigen::VectorXd q = random_arms(m, m.default_state(), both, rng);
    CollisionChecker arm(m, scene);
    const auto dropped = arm.restrict_to(right, q);
    const bool own = arm.in_collision(q);
    ASSERT_EQ(!dropped.empty() || own, full.in_collision(q)) << "state " << i;
    hits += full.in_collision(q) ? 1 : 0;
    dropped_only += !dropped.empty() && !own ? 1 : 0;
  }
  EXPECT_GT(hits, 50);
  EXPECT_GT(dropped_only, 10);  // the left arm alone in contact
}

TEST(Collision, NamesTheBodiesInContact) {
  const Scene scene = test::table_scene();
  CollisionChecker c(robot(), scene);
  const auto into_table = c.contacts(right_hand_at(Eigen::Vector3d(0.60, -0.35, 0.76)));
  EXPECT_TRUE(mentions(into_table, "table"))
      << (into_table.empty() ? "none" : to_string(into_table.front()));
  const auto into_cup = c.contacts(right_hand_at(Eigen::Vector3d(0.65, -0.15, 0.86)));
  EXPECT_TRUE(mentions(into_cup, "object cup"));
  // A hand closing on the cup may touch it.
  c.allow_contact("cup", robot().hand_links(Hand::kRight));
  EXPECT_FALSE(
      mentions(c.contacts(right_hand_at(Eigen::Vector3d(0.65, -0.15, 0.86))), "object cup"));
  EXPECT_THROW(c.allow_contact("saucer", {}), PlanningError);
}

TEST(Collision, OctomapBlocksWhatNoObjectExplains) {
  const RobotModel& m = robot();
  Scene scene = test::table_scene();
  const Eigen::Vector3d block(0.60, -0.35, 0.80);
  const auto map = test::table_octomap(scene, block);
  scene.set_octomap(map);
  // Voxels of the cup and the box are dropped, the block's are kept.
  std::size_t before = 0, after = 0;
  for (auto it = map->begin_leafs(); it != map->end_leafs(); ++it)
    before += map->isNodeOccupied(*it) ? 1 : 0;
  for (auto it = scene.octomap()->begin_leafs(); it != scene.octomap()->end_leafs(); ++it)
    after += scene.octomap()->isNodeOccupied(*it) ? 1 : 0;
  EXPECT_LT(after, before);
  EXPECT_GE(after, 27u);  // the 6 cm block in 2 cm voxels
  CollisionChecker c(m, scene);
  EXPECT_TRUE(mentions(c.contacts(right_hand_at(block + Eigen::Vector3d(0, 0, 0.06))), "octomap"));
  EXPECT_FALSE(c.in_collision(m.default_state()));
  // Grasping the cup: the hand at the cup meets the cup (allowed) but no voxel.
  c.allow_contact("cup", m.hand_links(Hand::kRight));
  EXPECT_TRUE(c.contacts(right_hand_at(Eigen::Vector3d(0.65, -0.15, 0.90))).empty());
}

TEST(Collision, AttachedObjectsMoveWithTheHand) {
  const RobotModel& m = robot();
  Scene scene = test::table_scene();
  const Eigen::VectorXd q = right_hand_at(Eigen::Vector3d(0.65, -0.15, 0.86));
  const LinkPoses p = forward_kinematics(m, q);
  const int tcp = m.tool_link(Hand::kRight);
  scene.attach("cup", tcp, p[static_cast<std::size_t>(tcp)], m.hand_links(Hand::kRight));
  EXPECT_TRUE(scene.attached_object("cup"));
  EXPECT_TRUE(scene.has_object("cup"));
  CollisionChecker c(m, scene);
  // Held, the cup no longer collides with the hand holding it.
  EXPECT_TRUE(c.contacts(q).empty());
  // Lowering the hand pushes the held cup into the table.
  const auto down = c.contacts(right_hand_at(Eigen::Vector3d(0.65, -0.15, 0.78)));
  bool cup_table = false;
  for (const auto& ct : down)
    cup_table = cup_table || (ct.first == "attached cup" && ct.second == "table");
  EXPECT_TRUE(cup_table);
  scene.detach("cup", p[static_cast<std::size_t>(tcp)]);
  EXPECT_TRUE(
      scene.object("cup").pose.translation().isApprox(Eigen::Vector3d(0.65, -0.15, 0.812), 1e-9));
}

TEST(Collision, UnknownObjects) {
  Scene scene = test::table_scene();
  EXPECT_THROW((void)scene.object("saucer"), PlanningError);
  EXPECT_THROW(scene.remove_object("saucer"), PlanningError);
  EXPECT_THROW(scene.move_object("saucer", Eigen::Isometry3d::Identity()), PlanningError);
  EXPECT_THROW(scene.attach("saucer", 0, Eigen::Isometry3d::Identity(), {}), PlanningError);
  EXPECT_THROW(scene.add_object({"cup", Shape::sphere(0.1), Eigen::Isometry3d::Identity()}),
               PlanningError);
  try {
    (void)scene.object("saucer");
  } catch (const PlanningError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kUnknownObject);
    EXPECT_EQ(e.value(), "saucer");
  }
}

}  // namespace
}  // namespace pbd::planning
