// Behaviour level: polyhedra, contacts, DOF classes of hand-made contact
// configurations (worked out on paper), sub-skill sequences of the three
// simulated tasks under pose noise, guarded moves, the BehaviourModel codec
// and bad input.

#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <random>

#include <nlohmann/json.hpp>
#include "assembly_demo.hpp"

#include "pbd/api/model_json.hpp"
#include "pbd/learning/behaviour/behaviour.hpp"
#include "pbd/store/model_store.hpp"
#include "sample_models.hpp"

using namespace pbd;
using learning::DofClass;
using learning::Polyhedron;

namespace {

constexpr DofClass kM = DofClass::kMaintaining;
constexpr DofClass kD = DofClass::kDetaching;
constexpr DofClass kC = DofClass::kConstraining;
constexpr DofClass kSM = DofClass::kSingularMaintaining;
constexpr DofClass kSD = DofClass::kSingularDetaching;

// Stated tolerance: pose noise up to these bounds (uniform, per axis) must
// not change any result below.
constexpr double kPosTol = 0.5e-3;  // m
constexpr double kRotTol = 5e-3;    // rad

Eigen::Isometry3d at(const Eigen::Vector3d& t) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = t;
  return p;
}

Eigen::Isometry3d perturb(const Eigen::Isometry3d& p, std::mt19937_64& rng, double pos,
                          double rot) {
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Vector3d rv(u(rng) * rot, u(rng) * rot, u(rng) * rot);
  Eigen::Isometry3d q = p;
  if (rv.norm() > 0)
    q.linear() = Eigen::AngleAxisd(rv.norm(), rv.normalized()).toRotationMatrix() * p.linear();
  q.translation() += Eigen::Vector3d(u(rng), u(rng), u(rng)) * pos;
  return q;
}

learning::ObjectTrack fixed_box(const std::string& id, const Eigen::Vector3d& lo,
                                const Eigen::Vector3d& hi) {
  return {id, "", Polyhedron::box(id, hi - lo, (hi + lo) / 2), {Eigen::Isometry3d::Identity()}};
}

// One-step demonstration: a 4 x 4 x 6 cm block with its frame at its bottom centre.
learning::ContactDemonstration one_step(const Eigen::Vector3d& block_at,
                                        std::vector<learning::ObjectTrack> env) {
  learning::ContactDemonstration d{
      {0.0},
      {"block", "", Polyhedron::box("block", {0.04, 0.04, 0.06}, {0, 0, 0.03}), {at(block_at)}},
      std::move(env)};
  return d;
}

// The hole of the peg-in-hole tests, 4 cm square, rim at z = 0, bottom at -5 cm.
std::vector<learning::ObjectTrack> hole_parts() {
  const double w = 0.02;
  const double t = 0.02;
  return {fixed_box("bottom", {-w - t, -w - t, -0.06}, {w + t, w + t, -0.05}),
          fixed_box("wall_px", {w, -w - t, -0.05}, {w + t, w + t, 0}),
          fixed_box("wall_nx", {-w - t, -w - t, -0.05}, {-w, w + t, 0}),
          fixed_box("wall_py", {-w, w, -0.05}, {w, w + t, 0}),
          fixed_box("wall_ny", {-w, -w - t, -0.05}, {w, -w, 0})};
}

learning::DofAnalysis dof_of(const learning::ContactDemonstration& d) {
  return learning::analyse_dof(learning::find_contacts(d, 0));
}

// Classes of a configuration, and again under pose noise within the stated
// tolerance on every object.
void expect_classes(const learning::ContactDemonstration& d, std::array<DofClass, 3> trans,
                    std::array<DofClass, 3> rot, const char* what) {
  const auto exact = dof_of(d);
  EXPECT_EQ(exact.translation, trans) << what;
  EXPECT_EQ(exact.rotation, rot) << what;
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    auto n = d;
    n.moved.poses[0] = perturb(n.moved.poses[0], rng, kPosTol, kRotTol);
    for (auto& e : n.environment) e.poses[0] = perturb(e.poses[0], rng, kPosTol, kRotTol);
    const auto noisy = dof_of(n);
    EXPECT_EQ(noisy.translation, trans) << what << " noisy trial " << trial;
    EXPECT_EQ(noisy.rotation, rot) << what << " noisy trial " << trial;
  }
}

}  // namespace

TEST(Polyhedron, BoxIsClosedConvexWithOutwardNormals) {
  const auto b = Polyhedron::box("b", {0.1, 0.2, 0.3});
  EXPECT_EQ(b.vertices().size(), 8u);
  EXPECT_EQ(b.edges().size(), 12u);
  for (std::size_t f = 0; f < b.faces().size(); ++f) {
    const int fi = static_cast<int>(f);
    // Outward: the centroid is behind every face.
    EXPECT_LT(b.normal(fi).dot(b.centroid()) - b.offset(fi), 0);
  }
}

TEST(Polyhedron, OpenOrConcaveSurfacesAreRejectedNamingTheObject) {
  auto v = std::vector<Eigen::Vector3d>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  std::vector<std::vector<int>> tetra = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  EXPECT_NO_THROW(Polyhedron::make("tet", v, tetra));
  auto open = tetra;
  open.pop_back();
  open.push_back({0, 2, 1});  // a face twice, one missing
  try {
    (void)Polyhedron::make("tet", v, open);
    FAIL() << "open surface accepted";
  } catch (const learning::BehaviourInputError& e) {
    EXPECT_EQ(e.object(), "tet");
    EXPECT_EQ(e.step(), -1);
  }
  auto three = tetra;
  three.pop_back();
  three.push_back({0, 1, 2});
  EXPECT_THROW((void)Polyhedron::make("tet3", v, three), learning::BehaviourInputError);
  // A vertex pushed inside makes it concave.
  auto dented = v;
  dented.push_back({0.1, 0.1, 0.1});
  std::vector<std::vector<int>> faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2},
                                         {1, 2, 4}, {2, 3, 4}, {3, 1, 4}};
  EXPECT_THROW((void)Polyhedron::make("dent", dented, faces), learning::BehaviourInputError);
}

TEST(Contacts, BlockOnPlaneHasFourVertexFaceContacts) {
  const auto d = one_step({0, 0, 0}, {fixed_box("table", {-0.5, -0.5, -0.05}, {0.5, 0.5, 0})});
  const auto c = learning::find_contacts(d, 0);
  ASSERT_EQ(c.size(), 4u);
  for (const auto& k : c) {
    EXPECT_EQ(k.kind, learning::ContactKind::kVertexFace);
    EXPECT_NEAR(k.normals.at(0).z(), 1.0, 1e-9);
    EXPECT_NEAR(k.point.z(), 0.0, 1e-9);
  }
  // Lifted beyond the tolerance: no contact.
  EXPECT_TRUE(learning::find_contacts(one_step({0, 0, 0.003}, d.environment), 0).empty());
}

TEST(Contacts, SingularKindsAreFound) {
  const std::vector<learning::ObjectTrack> cube = {
      fixed_box("cube", {-0.02, -0.02, -0.04}, {0.02, 0.02, 0})};
  // Block corner on the cube's corner: vertex-vertex.
  const auto vv = learning::find_contacts(one_step({0.04, 0.04, 0}, cube), 0);
  ASSERT_FALSE(vv.empty());
  EXPECT_TRUE(std::any_of(vv.begin(), vv.end(), [](const auto& c) {
    return c.kind == learning::ContactKind::kVertexVertex;
  }));
  for (const auto& c : vv) EXPECT_TRUE(learning::is_singular(c.kind));
  // Block bottom edge on the cube's top edge, shifted along it: parallel edges and vertex-edge.
  const auto pe = learning::find_contacts(one_step({0.04, 0.01, 0}, cube), 0);
  EXPECT_TRUE(std::any_of(pe.begin(), pe.end(), [](const auto& c) {
    return c.kind == learning::ContactKind::kParallelEdges;
  }));
  EXPECT_TRUE(std::any_of(pe.begin(), pe.end(), [](const auto& c) {
    return c.kind == learning::ContactKind::kVertexEdge;
  }));
  // Crossed edges: the block turned 45 deg about x stands on its bottom edge
  // (along x), which lies across the cube's top +x edge (along y).
  learning::ContactDemonstration crossed = one_step({0, 0, 0}, cube);
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d low = p.linear() * Eigen::Vector3d(0, -0.02, 0);  // that edge's middle
  p.translation() = Eigen::Vector3d(0.02, 0, 0) - low;
  crossed.moved.poses[0] = p;
  const auto ee = learning::find_contacts(crossed, 0);
  EXPECT_TRUE(std::any_of(ee.begin(), ee.end(), [](const auto& c) {
    return c.kind == learning::ContactKind::kEdgeEdge;
  }));
}

TEST(Dof, BlockOnAPlane) {
  // On paper: slides in x and y, lifts in z; spins about z, tips about x and y.
  expect_classes(one_step({0, 0, 0}, {fixed_box("table", {-0.5, -0.5, -0.05}, {0.5, 0.5, 0})}),
                 {kM, kM, kD}, {kD, kD, kM}, "block on plane");
  const auto dof =
      dof_of(one_step({0, 0, 0}, {fixed_box("table", {-0.5, -0.5, -0.05}, {0.5, 0.5, 0})}));
  EXPECT_EQ(dof.translation_sign[2], 1);  // it can only go up
  EXPECT_EQ(dof.restricted_translation(), 1);
  EXPECT_EQ(dof.restricted_rotation(), 2);
}

TEST(Dof, FreeBlockMaintainsEverything) {
  expect_classes(one_step({0, 0, 0.2}, {fixed_box("table", {-0.5, -0.5, -0.05}, {0.5, 0.5, 0})}),
                 {kM, kM, kM}, {kM, kM, kM}, "free");
}

TEST(Dof, BlockInACorner) {
  // Floor, a wall at x = 0 and one at y = 0 (the walls stand on the floor and
  // meet in the corner): every translation only away from a wall or the
  // floor; every rotation only by lifting off (about z: about an axis
  // outside the corner).
  const std::vector<learning::ObjectTrack> env = {
      fixed_box("floor", {-0.5, -0.5, -0.05}, {0.5, 0.5, 0}),
      fixed_box("wall_x", {-0.02, -0.02, 0}, {0, 0.4, 0.1}),
      fixed_box("wall_y", {0, -0.02, 0}, {0.4, 0, 0.1})};
  expect_classes(one_step({0.02, 0.02, 0}, env), {kD, kD, kD}, {kD, kD, kD}, "corner");
  // Against one wall only: x detaching, y slides along it.
  expect_classes(one_step({0.02, 0.2, 0}, env), {kD, kM, kD}, {kD, kD, kD}, "one wall");
}

TEST(Dof, PegInHole) {
  // Flush 4 cm peg half way in: no sideways motion, no rotation at all,
  // slides along z.
  expect_classes(one_step({0, 0, -0.025}, hole_parts()), {kC, kC, kM}, {kC, kC, kC},
                 "peg half way");
  // On the bottom: z only up.
  expect_classes(one_step({0, 0, -0.05}, hole_parts()), {kC, kC, kD}, {kC, kC, kC},
                 "peg on bottom");
  // At the entrance, bottom edges on the rim: singular contacts only. Down is
  // singular maintaining; sideways it slides onto the rim on one side and
  // leaves it on the other (singular detaching); rotations are analysed
  // without the singular contacts (maintaining) and marked singular.
  expect_classes(one_step({0, 0, 0}, hole_parts()), {kSD, kSD, kSM}, {kSM, kSM, kSM},
                 "peg at entrance");
  const auto entrance = dof_of(one_step({0, 0, 0}, hole_parts()));
  EXPECT_EQ(entrance.translation_sign[2], -1);
  EXPECT_EQ(entrance.restricted_translation(), 2);
  EXPECT_EQ(entrance.restricted_rotation(), 0);
}

TEST(SubSkillRule, Section46) {
  learning::DofAnalysis free;
  free.translation = {kM, kM, kM};
  free.rotation = {kM, kM, kM};
  learning::DofAnalysis on_plane = free;
  on_plane.translation = {kM, kM, kD};
  on_plane.rotation = {kD, kD, kM};
  using K = api::SubSkillKind;
  EXPECT_EQ(learning::assign_sub_skill(free, on_plane, false, 2), K::kMakeContactTranslation);
  // Perpendicular to the movement nothing changed: no sub-skill.
  EXPECT_EQ(learning::assign_sub_skill(free, on_plane, false, 0), std::nullopt);
  EXPECT_EQ(learning::assign_sub_skill(free, on_plane, true, 0), K::kMakeContactRotation);
  // Maintaining -> singular detaching is a make-contact too.
  auto sd = free;
  sd.translation[1] = kSD;
  EXPECT_EQ(learning::assign_sub_skill(free, sd, false, 1), K::kMakeContactTranslation);
  // From a non-maintaining class nothing is assigned.
  EXPECT_EQ(learning::assign_sub_skill(on_plane, on_plane, false, 2), std::nullopt);
  // Maintaining -> singular maintaining: the restricted DOF decide.
  auto slide_t = free;
  slide_t.translation = {kSD, kSD, kSM};
  slide_t.rotation = {kSM, kSM, kSM};
  EXPECT_EQ(learning::assign_sub_skill(free, slide_t, false, 2), K::kSlideTranslation);
  // The restricted DOF override the movement's kind.
  EXPECT_EQ(learning::assign_sub_skill(free, slide_t, true, 2), K::kSlideTranslation);
  auto slide_r = free;
  slide_r.translation = {kSM, kSM, kSM};
  slide_r.rotation = {kSM, kSD, kSM};
  EXPECT_EQ(learning::assign_sub_skill(free, slide_r, false, 0), K::kSlideRotation);
  EXPECT_EQ(learning::assign_sub_skill(free, slide_r, true, 0), K::kSlideRotation);
  // Neither grows: the movement's kind.
  auto slide_n = free;
  slide_n.translation = {kSM, kSM, kSM};
  slide_n.rotation = {kSM, kSM, kSM};
  EXPECT_EQ(learning::assign_sub_skill(free, slide_n, false, 0), K::kSlideTranslation);
  EXPECT_EQ(learning::assign_sub_skill(free, slide_n, true, 0), K::kSlideRotation);
  EXPECT_THROW((void)learning::assign_sub_skill(free, free, false, 3), std::out_of_range);
}

namespace {

struct SequenceCheck {
  int runs = 0;
  int correct = 0;
};

bool same_sequence(const api::BehaviourModel& got, const std::vector<api::SubSkill>& truth,
                   std::string& why) {
  if (got.sub_skills.size() != truth.size()) {
    why = "got " + std::to_string(got.sub_skills.size()) + " sub-skills, expected " +
          std::to_string(truth.size());
    for (const auto& s : got.sub_skills)
      why += std::string(" ") + std::string(api::to_string(s.kind));
    return false;
  }
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const auto& g = got.sub_skills[i];
    const auto& t = truth[i];
    if (g.kind != t.kind || !g.direction.isApprox(t.direction) ||
        g.environment_object != t.environment_object || g.moved_object != t.moved_object ||
        g.stop_s <= t.start_s || g.stop_s > t.stop_s + 0.2) {
      why = "sub-skill " + std::to_string(i) + ": " + std::string(api::to_string(g.kind)) +
            " env " + g.environment_object + " stop " + std::to_string(g.stop_s) + " vs " +
            std::string(api::to_string(t.kind)) + " env " + t.environment_object + " stop " +
            std::to_string(t.stop_s);
      return false;
    }
  }
  return true;
}

// The contact state changes once the object is within the tolerance of its
// goal, so a sub-skill ends inside the scripted motion (up to 0.2 s after
// it for the tolerance band crossed while slowing down).
SequenceCheck run(sim::AssemblyTask task, const sim::PoseNoise& noise, int seeds, bool expect,
                  const learning::BehaviourOptions& options = {}, int first_seed = 0) {
  SequenceCheck c;
  for (int s = first_seed; s < first_seed + seeds; ++s) {
    const auto rec = sim::record_assembly(task, noise, 1000 + static_cast<std::uint64_t>(s));
    const auto analysis = learning::analyse_behaviour(test::to_demonstration(rec), options);
    std::string why;
    ++c.runs;
    if (same_sequence(analysis.model, rec.truth, why)) {
      ++c.correct;
    } else if (expect) {
      ADD_FAILURE() << "task " << static_cast<int>(task) << " seed " << s << ": " << why;
    }
  }
  return c;
}

}  // namespace

TEST(Behaviour, PegInHoleGivesSlideThenMakeContact) {
  // §6.2: the peg reaches the hole (maintaining -> singular maintaining in z,
  // translational restricted DOF 0 -> 2: slide in translation), slides in,
  // and hits the bottom (maintaining -> detaching: make-contact in translation).
  const auto rec = sim::record_assembly(sim::AssemblyTask::kPegInHole, {}, 1);
  const auto a = learning::analyse_behaviour(test::to_demonstration(rec));
  ASSERT_EQ(a.model.sub_skills.size(), 2u);
  EXPECT_EQ(a.model.sub_skills[0].kind, api::SubSkillKind::kSlideTranslation);
  EXPECT_EQ(a.model.sub_skills[1].kind, api::SubSkillKind::kMakeContactTranslation);
  for (const auto& s : a.model.sub_skills) {
    EXPECT_TRUE(s.direction.isApprox(-Eigen::Vector3d::UnitZ()));
    EXPECT_EQ(s.moved_object, "peg");
    EXPECT_EQ(s.environment_object, "hole");
    EXPECT_GT(s.distance, 0.02);
  }
  // Translational classes of the states: free, entrance (singular), inside,
  // on the bottom. (Just below the rim the contact points on the walls span
  // less than the rotation tolerance, so a short extra state may appear in
  // which the rotations still count as maintaining.)
  std::vector<std::array<DofClass, 3>> trans;
  for (const auto& s : a.states) {
    if (trans.empty() || trans.back() != s.dof.translation) trans.push_back(s.dof.translation);
  }
  const std::vector<std::array<DofClass, 3>> expected = {
      {kM, kM, kM}, {kSD, kSD, kSM}, {kC, kC, kM}, {kC, kC, kD}};
  EXPECT_EQ(trans, expected);
}

TEST(Behaviour, AllTasksUnderPoseNoiseWithinTolerance) {
  // Tracker noise: sigma 0.3 mm and 3 mrad on every object and step (3 sigma
  // within the 2 mm contact tolerance). 20 seeds per task, all correct.
  const sim::PoseNoise noise{0.3e-3, 3e-3};
  for (const auto task : {sim::AssemblyTask::kPegInHole, sim::AssemblyTask::kBoxOnTable,
                          sim::AssemblyTask::kBlockIntoCorner}) {
    const auto c = run(task, noise, 20, true);
    EXPECT_EQ(c.correct, c.runs) << "task " << static_cast<int>(task);
  }
}

TEST(Behaviour, NoiseSweepPrintsAccuracy) {
  // Where the analysis breaks (printed; asserted only at the stated
  // tolerance): fraction of correct sequences over 10 seeds per task, with
  // the default 2 mm contact tolerance and with one of 6 sigma. Past about
  // sigma = 0.45 mm the default tolerance reports interpenetration (by design).
  for (const double sigma_mm : {0.2, 0.3, 0.45, 0.6, 1.0, 1.5}) {
    const sim::PoseNoise noise{sigma_mm * 1e-3, sigma_mm * 1e-2};
    for (const bool scaled : {false, true}) {
      learning::BehaviourOptions o;
      if (scaled) o.contact.distance_m = std::max(2e-3, 6 * sigma_mm * 1e-3);
      int ok = 0;
      int all = 0;
      int errors = 0;
      for (const auto task : {sim::AssemblyTask::kPegInHole, sim::AssemblyTask::kBoxOnTable,
                              sim::AssemblyTask::kBlockIntoCorner}) {
        for (int s = 0; s < 10; ++s) {
          ++all;
          try {
            const auto c = run(task, noise, 1, false, o, 100 + s);
            ok += c.correct;
          } catch (const learning::BehaviourInputError&) {
            ++errors;
          }
        }
      }
      std::cout << "noise sigma " << sigma_mm << " mm / " << sigma_mm * 10
                << " mrad, contact tolerance " << o.contact.distance_m * 1e3 << " mm: " << ok << "/"
                << all << " correct, " << errors << " interpenetration errors\n";
      if (sigma_mm <= 0.3) {
        EXPECT_EQ(ok, all);
      }
    }
  }
}

TEST(Behaviour, GuardedMovesFollowTheSubSkills) {
  const auto rec = sim::record_assembly(sim::AssemblyTask::kBoxOnTable, {}, 3);
  const auto a = learning::analyse_behaviour(test::to_demonstration(rec));
  const auto moves = learning::guarded_moves(a.model);
  ASSERT_EQ(moves.size(), a.model.sub_skills.size());
  ASSERT_EQ(moves.size(), 2u);
  EXPECT_FALSE(moves[0].rotation);
  EXPECT_TRUE(moves[1].rotation);
  EXPECT_EQ(moves[0].stop, learning::GuardStop::kContact);
  EXPECT_NEAR(moves[1].max_travel, 1.5 * a.model.sub_skills[1].distance, 1e-12);
  // The turn is about the edge it stood on: a bottom edge, on the table.
  EXPECT_NEAR(moves[1].axis_point.z(), 0.0, 2e-3);
  const auto peg = learning::analyse_behaviour(
      test::to_demonstration(sim::record_assembly(sim::AssemblyTask::kPegInHole, {}, 3)));
  const auto pm = learning::guarded_moves(peg.model);
  ASSERT_EQ(pm.size(), 2u);
  EXPECT_EQ(pm[0].stop, learning::GuardStop::kStateChange);
  EXPECT_EQ(pm[1].stop, learning::GuardStop::kContact);
  api::BehaviourModel bad = a.model;
  bad.sub_skills[1].direction = Eigen::Vector3d(0, 2, 0);
  try {
    (void)learning::guarded_moves(bad);
    FAIL();
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "sub_skills[1].direction");
  }
}

TEST(Behaviour, ModelRoundTripsThroughJson) {
  const auto a = learning::analyse_behaviour(test::to_demonstration(
      sim::record_assembly(sim::AssemblyTask::kBlockIntoCorner, {0.3e-3, 3e-3}, 5)));
  ASSERT_EQ(a.model.sub_skills.size(), 3u);
  const auto j = api::to_json(a.model);
  const auto back = api::behaviour_model_from_json(j);
  ASSERT_EQ(back.sub_skills.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(back.sub_skills[i].kind, a.model.sub_skills[i].kind);
    EXPECT_EQ(back.sub_skills[i].distance, a.model.sub_skills[i].distance);
    EXPECT_TRUE(back.sub_skills[i].axis_point.isApprox(a.model.sub_skills[i].axis_point));
    EXPECT_EQ(back.sub_skills[i].environment_object, a.model.sub_skills[i].environment_object);
  }
  auto broken = j;
  broken["sub_skills"][2]["distance"] = "far";
  try {
    (void)api::behaviour_model_from_json(broken, "behaviour");
    FAIL();
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "behaviour.sub_skills[2].distance");
  }
}

TEST(Behaviour, StoredWithItsTaskModel) {
  // The behaviour model of the peg-in-hole rides in the task model through
  // the model store (SQLite) and comes back unchanged.
  const auto a = learning::analyse_behaviour(test::to_demonstration(
      sim::record_assembly(sim::AssemblyTask::kPegInHole, {0.3e-3, 3e-3}, 8)));
  auto model = test::sample_model(1, 1, "peg-task");
  model.behaviour = a.model;
  model.behaviour->sub_skills[0].action_index = 0;
  const auto dir =
      std::filesystem::temp_directory_path() / ("pbd_behaviour_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  {
    auto store = store::open_sqlite_store(dir / "models.db");
    ASSERT_TRUE(store->put(model));
    const auto back = store->get("peg-task");
    ASSERT_TRUE(back);
    ASSERT_TRUE(back.value().behaviour);
    EXPECT_EQ(api::to_json(*back.value().behaviour), api::to_json(*model.behaviour));
    ASSERT_EQ(back.value().behaviour->sub_skills.size(), 2u);
    EXPECT_EQ(back.value().behaviour->sub_skills[0].kind, api::SubSkillKind::kSlideTranslation);
  }
  std::filesystem::remove_all(dir);
}

TEST(Behaviour, AttachedSubSkillsRefineTheReleaseOfTheirHold) {
  // The peg-in-hole's analysed sub-skills both happen while the peg is held
  // (grasp 0 .. release 1): both refine the release.
  const auto rec = sim::record_assembly(sim::AssemblyTask::kPegInHole, {0.3e-3, 3e-3}, 3);
  const api::TaskModel peg = test::assembly_task(rec);
  ASSERT_TRUE(peg.behaviour);
  ASSERT_EQ(peg.behaviour->sub_skills.size(), 2u);
  for (const auto& s : peg.behaviour->sub_skills) EXPECT_EQ(s.action_index, std::optional<int>(1));
  // Through the task-model codec with the indices.
  const api::TaskModel back = api::task_model_from_json(api::to_json(peg));
  ASSERT_TRUE(back.behaviour);
  EXPECT_EQ(back.behaviour->sub_skills.at(1).action_index, std::optional<int>(1));

  // The rule, case by case, on a hand-made task: cup taken and released by
  // the right hand (the release names no object), the peg taken by the left
  // hand, handed over, released by the right; a box taken and never released.
  const auto act = [](api::ActionSymbol sym, api::ActionHand h, std::optional<std::string> obj,
                      double a, double b) {
    api::HandAction x;
    x.action_symbol.value = sym;
    x.hand.value = h;
    x.object_model.value = std::move(obj);
    x.time_stamp.value = {a, b};
    return x;
  };
  using S = api::ActionSymbol;
  using H = api::ActionHand;
  api::TaskModel t;
  t.id = "rule";
  t.actions = {act(S::kPowerGrasp, H::kRight, "cup", 1, 1.5),
               act(S::kRelease, H::kRight, std::nullopt, 4, 4.5),
               act(S::kPrecisionGrasp, H::kLeft, "peg", 5, 5.5),
               act(S::kHandOver, H::kLeft, "peg", 6, 7),
               act(S::kRelease, H::kRight, "peg", 9, 9.5),
               act(S::kPowerGrasp, H::kRight, "box", 10, 10.5)};
  const auto skill = [](const std::string& obj, double a, double b) {
    api::SubSkill s;
    s.moved_object = obj;
    s.start_s = a;
    s.stop_s = b;
    s.action_index = 5;  // stale: attach_behaviour replaces it
    return s;
  };
  api::BehaviourModel b;
  b.sub_skills = {skill("cup", 2, 3.8),     // in the cup's hold -> its release, 1
                  skill("cup", 4.2, 4.54),  // ends within the 0.05 s slack after the release -> 1
                  skill("cup", 4.6, 4.8),   // after the release: the cup is not held -> none
                  skill("cup", 0.5, 2),     // starts before the grasp -> none
                  skill("peg", 7.5, 8.5),   // the hold passes through the hand-over -> release 4
                  skill("peg", 2, 3),       // the peg is not held yet -> none
                  skill("box", 11, 12),     // held, never released: nothing is put down -> none
                  skill("bottle", 2, 3)};   // an object no action names -> none
  const std::vector<std::optional<int>> expected = {
      1, 1, std::nullopt, std::nullopt, 4, std::nullopt, std::nullopt, std::nullopt};
  for (std::size_t i = 0; i < b.sub_skills.size(); ++i)
    EXPECT_EQ(learning::refined_action(t, b.sub_skills[i]), expected[i]) << "sub-skill " << i;
  EXPECT_EQ(learning::attach_behaviour(t, b), 3);
  ASSERT_TRUE(t.behaviour);
  for (std::size_t i = 0; i < expected.size(); ++i)
    EXPECT_EQ(t.behaviour->sub_skills[i].action_index, expected[i]) << "sub-skill " << i;
  // Without slack the one just after the release refines nothing.
  EXPECT_EQ(learning::refined_action(t, b.sub_skills[1], 0.0), std::nullopt);
}

TEST(Behaviour, BadInputNamesObjectAndStep) {
  auto d = test::to_demonstration(sim::record_assembly(sim::AssemblyTask::kPegInHole, {}, 2));
  {
    auto n = d;
    n.moved.poses[17].translation().x() = std::numeric_limits<double>::quiet_NaN();
    try {
      (void)learning::analyse_behaviour(n);
      FAIL();
    } catch (const learning::BehaviourInputError& e) {
      EXPECT_EQ(e.object(), "peg");
      EXPECT_EQ(e.step(), 17);
      EXPECT_NE(std::string(e.what()).find("time step 17"), std::string::npos) << e.what();
    }
  }
  {
    // The peg pushed 5 mm into a wall at one step.
    auto n = d;
    const int step = static_cast<int>(n.stamps_s.size()) - 1;
    n.moved.poses[static_cast<std::size_t>(step)].translation().x() += 5e-3;
    try {
      (void)learning::analyse_behaviour(n);
      FAIL();
    } catch (const learning::BehaviourInputError& e) {
      EXPECT_EQ(e.step(), step);
      EXPECT_NE(std::string(e.what()).find("interpenetrates"), std::string::npos) << e.what();
    }
  }
  {
    auto n = d;
    n.environment[1].poses.pop_back();
    try {
      (void)learning::analyse_behaviour(n);
      FAIL();
    } catch (const learning::BehaviourInputError& e) {
      EXPECT_EQ(e.object(), "hole.bottom");
    }
  }
  {
    // A NaN on an environment part names that part (static averaging must not hide it).
    auto n = d;
    n.environment[2].poses[9].linear()(0, 0) = std::numeric_limits<double>::quiet_NaN();
    try {
      (void)learning::analyse_behaviour(n);
      FAIL();
    } catch (const learning::BehaviourInputError& e) {
      EXPECT_EQ(e.object(), n.environment[2].id);
      EXPECT_EQ(e.step(), 9);
    }
  }
  {
    // A rotation that is not orthonormal.
    auto n = d;
    n.moved.poses[3].linear() *= 1.1;
    try {
      (void)learning::analyse_behaviour(n);
      FAIL();
    } catch (const learning::BehaviourInputError& e) {
      EXPECT_EQ(e.object(), "peg");
      EXPECT_EQ(e.step(), 3);
      EXPECT_EQ(e.field(), "peg.steps[3].pose.rotation");
    }
  }
  {
    auto n = d;
    n.stamps_s[5] = n.stamps_s[4];
    EXPECT_THROW((void)learning::analyse_behaviour(n), learning::BehaviourInputError);
  }
}
