// A task request as pbd-motion serves it, without DDS: the planning scene of
// a SceneDescription, matching the model's objects in it, the plan document
// and its schema, and the bundled pour performed in data/scenes/pour-new-scene.json.

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <typeinfo>

#include "assembly_demo.hpp"
#include "json_schema.hpp"
#include "pbd/api/error.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/planning/tasks/plan_request.hpp"
#include "pour_model.hpp"
#include "robot_fixture.hpp"

namespace pbd::planning {
namespace {

using test::robot;

const api::ObjectCatalog& catalog() {
  static const api::ObjectCatalog c = api::load_object_catalog(api::default_object_catalog_path());
  return c;
}

std::array<double, api::kHueBins> hue(int bin, double other_bin_share = 0, int other = 0) {
  std::array<double, api::kHueBins> h{};
  h[static_cast<std::size_t>(bin)] = 1 - other_bin_share;
  h[static_cast<std::size_t>(other)] += other_bin_share;
  return h;
}

api::SceneObjectEntry entry(const std::string& id, const std::string& label, double x, double y,
                            int hue_bin = -1) {
  api::SceneObjectEntry e;
  e.id = id;
  e.label = label;
  e.position = Eigen::Vector3d(x, y, 0);
  if (hue_bin >= 0) e.hue_histogram = hue(hue_bin);
  return e;
}

api::ObjectModel model_object(const std::string& id, const std::string& label, int hue_bin,
                              const Eigen::Vector3d& dims) {
  api::ObjectModel o;
  o.id = id;
  o.label = label;
  o.hue_histogram = hue(hue_bin);
  o.dimensions = dims;
  return o;
}

// pbd-motion's set-up in these tests: the robot, its catalogue, its default state as start.
MotionSetup default_setup() {
  MotionSetup setup;
  setup.robot = &robot();
  setup.catalog = &catalog();
  setup.start = robot().default_state();
  return setup;
}

api::SceneDescription pour_scene() {
  std::ifstream in(std::string(PBD_DATA_DIR) + "/scenes/pour-new-scene.json");
  return api::scene_from_json(nlohmann::json::parse(in), "scene");
}

TEST(Matching, BindsByLabelThenHueAmongLookAlikes) {
  api::TaskModel task;
  task.objects = {model_object("obj0", "cup", 6, {0.08, 0.08, 0.1}),
                  model_object("obj1", "cup", 2, {0.08, 0.08, 0.1}),
                  model_object("obj2", "bottle", 4, {0.07, 0.07, 0.25})};
  api::SceneDescription s;
  // Distractors: cups of other hues, a bottle-coloured plate.
  s.objects = {entry("cup-blue", "cup", 0.1, 0.1, 9), entry("cup-red", "cup", 0.2, 0.1, 2),
               entry("plate", "plate", 0, 0, 4), entry("cup-green", "cup", -0.2, 0.1, 6),
               entry("bottle", "bottle", 0.3, -0.1, 5)};
  const auto r = match_objects(task, s, catalog());
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r.value().binding.at("obj0"), "cup-green");
  EXPECT_EQ(r.value().binding.at("obj1"), "cup-red");
  // The only bottle, although its hue is off by a bin.
  EXPECT_EQ(r.value().binding.at("obj2"), "bottle");
  ASSERT_EQ(r.value().objects.size(), 3u);
  EXPECT_EQ(r.value().objects[0].model_object, "obj0");
  EXPECT_NEAR(r.value().objects[0].hue_distance, 0, 1e-12);
  EXPECT_NEAR(r.value().objects[2].hue_distance, 1, 1e-12);
}

TEST(Matching, SizeTellsApartObjectsOfOneHue) {
  api::TaskModel task;
  task.objects = {model_object("small", "unknown", 3, {0.05, 0.05, 0.05}),
                  model_object("tall", "unknown", 3, {0.05, 0.05, 0.30})};
  api::SceneDescription s;
  s.objects = {entry("a", "unknown", 0, 0, 3), entry("b", "unknown", 0.2, 0, 3)};
  s.objects[0].dimensions = {0.06, 0.05, 0.28};
  s.objects[1].dimensions = {0.05, 0.06, 0.06};
  const auto r = match_objects(task, s, catalog());
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r.value().binding.at("small"), "b");
  EXPECT_EQ(r.value().binding.at("tall"), "a");
}

TEST(Matching, AMissingObjectIsAFailureNamingIt) {
  api::TaskModel task;
  task.objects = {model_object("obj0", "cup", 6, {0.08, 0.08, 0.1}),
                  model_object("obj1", "bottle", 4, {0.07, 0.07, 0.25})};
  api::SceneDescription s;
  s.objects = {entry("cup", "cup", 0, 0, 6), entry("soda", "soda", 0.2, 0, 4)};
  const auto r = match_objects(task, s, catalog());
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().model_object, "obj1");
  EXPECT_EQ(r.error().label, "bottle");
  EXPECT_EQ(r.error().field, "scene.objects");
  EXPECT_EQ(r.error().message, "the task needs a 'bottle' (obj1) and the scene has none");
  // Two cups needed, one there.
  task.objects[1] = model_object("obj1", "cup", 2, {0.08, 0.08, 0.1});
  const auto two = match_objects(task, s, catalog());
  ASSERT_FALSE(two);
  EXPECT_EQ(two.error().label, "cup");
  EXPECT_NE(two.error().message.find("needs 2 'cup' objects (obj0 and obj1) and the scene has 1"),
            std::string::npos)
      << two.error().message;
}

TEST(Matching, LookAlikesAreAmbiguous) {
  api::TaskModel task;
  task.objects = {model_object("obj0", "cup", 6, {0.08, 0.08, 0.1})};
  api::SceneDescription s;
  s.objects = {entry("cup-a", "cup", 0, 0, 6), entry("cup-b", "cup", 0.2, 0, 6)};
  const auto r = match_objects(task, s, catalog());
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().model_object, "obj0");
  EXPECT_NE(r.error().message.find("cup-a and cup-b"), std::string::npos) << r.error().message;
  // A measured hue makes the choice.
  s.objects[1].hue_histogram = hue(8);
  EXPECT_TRUE(match_objects(task, s, catalog()));
}

std::string numbered(const char* prefix, int i) {
  std::string s(prefix);
  s += std::to_string(i);
  return s;
}

TEST(Matching, ManyLookAlikeLabelsStayFast) {
  // 30 cups in the model and 31 in the scene, each a hue of its own but
  // one: 31!/1! assignments are too many to search; the greedy pass binds
  // each to the cup of its hue (a request like this must not hold the planner).
  api::TaskModel task;
  api::SceneDescription s;
  for (int i = 0; i < 31; ++i) {
    api::ObjectModel o = model_object(numbered("m", i), "cup", 0, {0.08, 0.08, 0.1});
    o.hue_histogram = hue(i % 12, 0.5 * (i / 12) / 3.0, (i + 5) % 12);
    if (i < 30) task.objects.push_back(o);
    api::SceneObjectEntry e = entry(numbered("s", i), "cup", 0.01 * i, 0);
    e.hue_histogram = o.hue_histogram;
    s.objects.push_back(e);
  }
  const auto r = match_objects(task, s, catalog());
  ASSERT_TRUE(r) << r.error().message;
  for (int i = 0; i < 30; ++i) EXPECT_EQ(r.value().binding.at(numbered("m", i)), numbered("s", i));
}

TEST(SceneBuilding, CatalogueGeometryOnTheTableInTheRobotFrame) {
  api::SceneDescription d;
  d.objects = {entry("b", "bottle", 0.2, -0.1), entry("box", "unknown", -0.3, 0.1)};
  d.objects[0].yaw = 0.5;
  d.objects[1].dimensions = {0.1, 0.05, 0.2};
  const TableSetup t;
  const Scene s = build_scene(d, catalog(), t);
  ASSERT_TRUE(s.table());
  EXPECT_TRUE(s.table()->pose.isApprox(t.pose));
  ASSERT_EQ(s.objects().size(), 2u);
  // The bottle: its body cylinder over its whole height (0.205 m), standing
  // on the table at table (0.2, -0.1): root (0.75 - 0.1, -0.2).
  const SceneObject& b = s.object("b");
  EXPECT_EQ(b.shape.type, Shape::Type::kCylinder);
  EXPECT_NEAR(b.shape.size.x(), 0.0325, 1e-9);
  EXPECT_NEAR(b.shape.size.y(), 0.205, 1e-9);
  EXPECT_TRUE(
      b.pose.translation().isApprox(Eigen::Vector3d(0.65, -0.2, 0.75 + t.clearance + 0.1025), 1e-9))
      << b.pose.translation().transpose();
  EXPECT_NEAR(b.pose.linear().col(2).z(), 1, 1e-12);  // upright
  const SceneObject& box = s.object("box");
  EXPECT_EQ(box.shape.type, Shape::Type::kBox);
  EXPECT_TRUE(box.shape.size.isApprox(Eigen::Vector3d(0.1, 0.05, 0.2)));
  EXPECT_TRUE(
      box.pose.translation().isApprox(Eigen::Vector3d(0.85, 0.3, 0.75 + t.clearance + 0.1), 1e-9));
  // Given dimensions scale a catalogue object's shape.
  api::SceneDescription big;
  big.objects = {entry("c", "cup", 0, 0)};
  big.objects[0].dimensions = {0.2, 0.2, 0.19};
  const Scene sb = build_scene(big, catalog(), t);
  EXPECT_NEAR(sb.object("c").shape.size.y(), 0.19, 1e-9);
  EXPECT_GT(sb.object("c").shape.size.x(), 0.06);
}

TEST(SceneBuilding, BadEntriesNameTheField) {
  auto field_of = [](const api::SceneDescription& d) {
    try {
      (void)build_scene(d, catalog());
    } catch (const api::InputError& e) {
      return e.field();
    }
    return std::string("no error");
  };
  api::SceneDescription d;
  d.objects = {entry("a", "cup", 0, 0), entry("b", "teapot", 0.2, 0)};
  EXPECT_EQ(field_of(d), "scene.objects[1].label");
  d.objects[1] = entry("b", "unknown", 0.2, 0);
  EXPECT_EQ(field_of(d), "scene.objects[1].dimensions");
  d.objects.pop_back();
  d.octomap_path = "/nonexistent/table.bt";
  EXPECT_EQ(field_of(d), "scene.octomap_path");
  const auto not_a_map = std::filesystem::temp_directory_path() / "pbd-motion-not-a-map.bt";
  std::ofstream(not_a_map) << "hello";
  d.octomap_path = not_a_map.string();
  EXPECT_EQ(field_of(d), "scene.octomap_path");
  std::filesystem::remove(not_a_map);
}

TEST(SceneBuilding, TheOctomapFileIsMovedIntoTheRobotFrame) {
  // A 4 cm block on the table at table (0.3, 0.1), 10 cm up, and voxels
  // inside a known object (which are dropped).
  octomap::OcTree map(0.02);
  for (double x = -0.02; x <= 0.02 + 1e-9; x += 0.02)
    for (double y = -0.02; y <= 0.02 + 1e-9; y += 0.02)
      for (double z = 0.08; z <= 0.12 + 1e-9; z += 0.02)
        map.updateNode(octomap::point3d(0.3 + x, 0.1 + y, z), true);
  map.updateNode(octomap::point3d(-0.2f, 0.0f, 0.05f), true);  // inside the cup
  map.updateInnerOccupancy();
  const auto path = std::filesystem::temp_directory_path() / "pbd-motion-table.bt";
  ASSERT_TRUE(map.writeBinary(path.string()));
  api::SceneDescription d;
  d.objects = {entry("cup", "cup", -0.2, 0)};
  d.octomap_path = path.string();
  const Scene s = build_scene(d, catalog());
  std::filesystem::remove(path);
  ASSERT_TRUE(s.octomap());
  // Table (0.3, 0.1, 0.1) is root (0.85, -0.3, 0.85): every occupied voxel
  // is the block's (re-gridded in the root frame), none is the cup's.
  int occupied = 0;
  for (auto it = s.octomap()->begin_leafs(); it != s.octomap()->end_leafs(); ++it) {
    if (!s.octomap()->isNodeOccupied(*it)) continue;
    ++occupied;
    EXPECT_LT((Eigen::Vector3d(it.getX(), it.getY(), it.getZ()) - Eigen::Vector3d(0.85, -0.3, 0.85))
                  .cwiseAbs()
                  .maxCoeff(),
              0.045)
        << it.getX() << " " << it.getY() << " " << it.getZ();
  }
  EXPECT_GT(occupied, 0);
}

struct Planned {
  api::TaskModel task;
  PlanOutcome outcome;
};

// The bundled pour demonstration's model planned in the new scene.
const Planned& planned_pour() {
  static const Planned p = [] {
    Planned out;
    out.task = pbd::test::pour_model();
    const MotionSetup setup = default_setup();
    MotionPlanner planner(robot());
    auto r = plan_request(planner, setup, out.task, pour_scene(), "pour-demo-plan");
    if (!r) throw std::runtime_error(r.error().message);
    out.outcome = std::move(r.value());
    return out;
  }();
  return p;
}

TEST(PourDemo, TheOtherArmsInTheNewScene) {
  const Planned& p = planned_pour();
  // The model: the left hand holds the cup, the right hand pours the bottle.
  ASSERT_EQ(p.task.actions.size(), 4u);
  EXPECT_EQ(p.task.actions[0].hand.value, api::ActionHand::kLeft);
  EXPECT_EQ(p.task.actions[1].action_symbol.value, api::ActionSymbol::kPour);
  EXPECT_EQ(p.task.actions[1].hand.value, api::ActionHand::kRight);
  const PlanOutcome& o = p.outcome;
  for (const auto& e : o.explanations) std::printf("  %s\n", e.c_str());
  for (const auto& f : o.fallbacks) std::printf("  fallback: %s\n", f.c_str());
  std::printf("plan_task: %.2f s (this run; budgets 1 s a motion), plan document %zu bytes\n",
              o.planning_time_s, o.plan_json.size());
  ASSERT_TRUE(o.complete);
  EXPECT_TRUE(o.goal_reached);
  const auto doc = nlohmann::json::parse(o.plan_json);
  const auto& a = doc.at("actions");
  ASSERT_EQ(a.size(), 4u);
  // The cup stands out of the left hand's reach: Hand dropped, the right arm takes it.
  EXPECT_EQ(a[0].at("hand_used"), "right");
  bool hand_dropped = false;
  for (const auto& d : a[0].at("dropped"))
    if (d.at("attribute") == "hand") {
      hand_dropped = true;
      EXPECT_NE(d.at("reason").get<std::string>().find("the left hand cannot reach the cup-1"),
                std::string::npos)
          << d;
    }
  EXPECT_TRUE(hand_dropped);
  // So the right hand is busy: the left arm takes the bottle and pours.
  EXPECT_EQ(a[1].at("hand_used"), "left");
  EXPECT_NE(a[1].at("explanation")
                .get<std::string>()
                .find("Poured from the bottle-1 into the cup-1 with the left hand"),
            std::string::npos);
  bool pour_motion = false;
  for (const auto& m : a[1].at("motions")) pour_motion = pour_motion || m.at("kind") == "pour";
  EXPECT_TRUE(pour_motion);
  // The new dish is not bound to anything; both model objects are.
  ASSERT_EQ(doc.at("binding").size(), 2u);
  for (const auto& b : doc.at("binding")) EXPECT_NE(b.at("scene_object"), "dish-1");
  // Executed: poured over the cup.
  const auto& goals = doc.at("execution").at("goals");
  ASSERT_EQ(goals.size(), 1u);
  EXPECT_TRUE(goals[0].at("ok").get<bool>());
  EXPECT_EQ(goals[0].at("object"), "bottle-1");
  EXPECT_EQ(goals[0].at("reference"), "cup-1");
}

TEST(PlanDocument, ValidatesAgainstItsSchemaAndStaysCompact) {
  const PlanOutcome& o = planned_pour().outcome;
  const pbd::test::JsonSchema schema(std::string(PBD_SCHEMA_DIR) + "/plan.schema.json");
  const auto doc = nlohmann::json::parse(o.plan_json);
  EXPECT_EQ(schema.validate(doc), std::vector<std::string>{});
  EXPECT_LT(o.plan_json.size(), 200'000u) << "a plan of a few actions should not be megabytes";
  std::size_t thinned = 0;
  for (const auto& a : doc.at("actions"))
    for (const auto& m : a.at("motions")) {
      if (m.at("trajectory").is_null()) continue;
      const auto& t = m.at("trajectory");
      // 20 evenly spread points and the waypoints (at rest: every velocity 0).
      std::size_t at_rest = 0;
      for (const auto& pt : t.at("points")) {
        const auto& v = pt.at("velocities");
        at_rest += std::all_of(v.begin(), v.end(),
                               [](const auto& x) { return x.template get<double>() == 0; });
      }
      EXPECT_LE(t.at("points").size(), 20u + at_rest);
      EXPECT_GE(t.at("points").size(), 2u);
      thinned += t.at("total_points").get<std::size_t>() > t.at("points").size();
      // The last point kept is the trajectory's end.
      const auto& last = t.at("points").back().at("time_from_start");
      EXPECT_NEAR(last.at("sec").get<double>() + last.at("nanosec").get<double>() * 1e-9,
                  t.at("duration_s").get<double>(), 1e-3);
    }
  EXPECT_GT(thinned, 0u);
  // A broken document is caught (the schema is not vacuous).
  auto bad = doc;
  bad["actions"][0]["motions"][0]["kind"] = "teleport";
  bad.erase("binding");
  EXPECT_EQ(schema.validate(bad).size(), 2u);
}

TEST(PourFallback, TheOtherArmPoursWhenTheBottleIsOutOfTheRightHandsReach) {
  // The cup on the table (nobody holds it), the bottle far on the left: the
  // right hand the model names cannot take it, so the left arm takes it and pours.
  api::TaskModel task;
  task.id = "pour-only";
  task.objects = {model_object("cup-m", "cup", 6, {0.08, 0.08, 0.1}),
                  model_object("bottle-m", "bottle", 4, {0.07, 0.07, 0.2})};
  api::HandAction pour;
  pour.action_symbol.value = api::ActionSymbol::kPour;
  pour.hand.value = api::ActionHand::kRight;
  pour.position.value = {0.25, -0.1, 0.06};
  pour.object_model.value = "bottle-m";
  pour.target_object = "cup-m";
  task.actions = {pour};
  api::SceneDescription s;
  s.objects = {entry("cup", "cup", -0.05, -0.2, 6), entry("bottle", "bottle", -0.3, -0.1, 4)};
  const MotionSetup setup = default_setup();
  MotionPlanner planner(robot());
  const auto r = plan_request(planner, setup, task, s, "p");
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r.value().complete) << r.value().explanations.front();
  const auto doc = nlohmann::json::parse(r.value().plan_json);
  const auto& a = doc.at("actions").at(0);
  EXPECT_EQ(a.at("hand_used"), "left");
  ASSERT_FALSE(a.at("dropped").empty());
  EXPECT_EQ(a.at("dropped").back().at("attribute"), "hand");
  EXPECT_NE(a.at("dropped").back().at("reason").get<std::string>().find(
                "the right hand cannot reach the bottle"),
            std::string::npos)
      << a.at("dropped").back();
  for (const auto& m : a.at("motions")) EXPECT_EQ(m.at("hand"), "left");
}

TEST(HandOverFallback, TheOtherArmTakesWhatItHandsOver) {
  // A hand-over of a bottle nobody holds yet, by the right hand as the
  // model says; the bottle stands far on the left, out of the right hand's
  // reach: the left arm takes it and hands it to the right.
  api::TaskModel task;
  task.id = "hand-over-only";
  task.objects = {model_object("bottle-m", "bottle", 4, {0.07, 0.07, 0.2})};
  api::HandAction give;
  give.action_symbol.value = api::ActionSymbol::kHandOver;
  give.hand.value = api::ActionHand::kRight;
  give.position.value = {0.25, -0.1, 0.06};
  give.object_model.value = "bottle-m";
  task.actions = {give};
  api::SceneDescription s;
  s.objects = {entry("bottle", "bottle", -0.3, -0.1, 4)};
  const MotionSetup setup = default_setup();
  MotionPlanner planner(robot());
  const auto r = plan_request(planner, setup, task, s, "h");
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r.value().complete) << r.value().explanations.front();
  const auto doc = nlohmann::json::parse(r.value().plan_json);
  const auto& a = doc.at("actions").at(0);
  EXPECT_EQ(a.at("hand_used"), "left");
  ASSERT_FALSE(a.at("dropped").empty());
  EXPECT_EQ(a.at("dropped").back().at("attribute"), "hand");
  bool handed = false;
  for (const auto& m : a.at("motions"))
    if (m.at("kind") == "hand_over") {
      handed = true;
      EXPECT_EQ(m.at("hand"), "left");
      EXPECT_EQ(m.at("receiver"), "right");
    }
  EXPECT_TRUE(handed);
}

TEST(PlanRequest, PegInHoleCarriesItsGuardedMoves) {
  // What pbd-motion answers for a task model with a behaviour: the §6.2
  // peg-in-hole (its analysed sub-skills attached to the release) in a scene
  // as perception describes it, two 'unknown' boxes, with the default table
  // frame (turned by -90 degrees about z in the root frame). The hole is a
  // solid box to the planner (perception gives no cavities): the guarded
  // moves do not check the held peg against it, but they do check the hand,
  // so this scene's peg is 10 cm long (the hand holds its top 5 cm above
  // the hole; with the demonstration's 6 cm peg the fingertips would touch
  // the box, and the place falls back to a plain one).
  api::TaskModel task = ::pbd::test::assembly_task(
      ::pbd::test::moved_by(sim::record_assembly(sim::AssemblyTask::kPegInHole, {0.3e-3, 3e-3}, 3),
                            Eigen::Vector3d(-0.3, -0.1, 0)));
  task.objects[0].label = task.objects[1].label = "unknown";
  task.objects[0].dimensions = {0.03, 0.03, 0.06};
  task.objects[1].dimensions = {0.07, 0.07, 0.05};
  api::SceneDescription s;
  s.objects = {entry("peg-1", "unknown", 0.25, -0.20), entry("hole-1", "unknown", 0.10, -0.07)};
  s.objects[0].dimensions = {0.03, 0.03, 0.10};
  s.objects[1].dimensions = {0.07, 0.07, 0.05};
  const MotionSetup setup = default_setup();
  MotionPlanner planner(robot());
  const auto r = plan_request(planner, setup, task, s, "peg");
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r.value().complete) << r.value().explanations.back();
  const auto doc = nlohmann::json::parse(r.value().plan_json);
  const pbd::test::JsonSchema schema(std::string(PBD_SCHEMA_DIR) + "/plan.schema.json");
  EXPECT_EQ(schema.validate(doc), std::vector<std::string>{});
  const auto& release = doc.at("actions").at(1);
  EXPECT_TRUE(release.at("behaviour_fallback").is_null()) << release.at("behaviour_fallback");
  std::vector<std::string> kinds;
  for (const auto& m : release.at("motions")) {
    kinds.push_back(m.at("kind"));
    if (m.at("kind") == "guarded_move") {
      EXPECT_EQ(m.at("group"), "right_arm");
      EXPECT_EQ(m.at("sub_skill").at("direction"),
                nlohmann::json::array({0.0, 0.0, -1.0}));  // table frame
    }
  }
  EXPECT_EQ(kinds, (std::vector<std::string>{"transport", "guarded_move", "guarded_move", "release",
                                             "retreat"}));
  EXPECT_EQ(release.at("motions").at(1).at("sub_skill").at("kind"), "slide_translation");
  EXPECT_EQ(release.at("motions").at(2).at("sub_skill").at("kind"), "make_contact_translation");
  EXPECT_TRUE(doc.at("execution").at("goal_reached").get<bool>()) << doc.at("execution").dump();
}

TEST(PlanRequest, BadInput) {
  const MotionSetup setup = default_setup();
  MotionPlanner planner(robot());
  api::TaskModel empty;
  empty.id = "empty";
  try {
    (void)plan_request(planner, setup, empty, pour_scene(), "p");
    ADD_FAILURE() << "no error";
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "model.actions");
  }
  // Too many actions for one request.
  api::TaskModel huge = pbd::test::pour_model();
  while (huge.actions.size() <= setup.max_actions) huge.actions.push_back(huge.actions.back());
  try {
    (void)plan_request(planner, setup, huge, pour_scene(), "p");
    ADD_FAILURE() << "no error";
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "model.actions");
  }
  // A scene without the model's bottle: the expected failure, nothing planned.
  api::SceneDescription no_bottle = pour_scene();
  no_bottle.objects.erase(no_bottle.objects.begin() + 1);
  const auto r = plan_request(planner, setup, pbd::test::pour_model(), no_bottle, "p");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "the task needs a 'bottle' (obj1) and the scene has none");
}

// Numbers the scene codec accepts but no table holds: positions and sizes at
// its ±10 m limit (api::kMaxSceneExtent_m), sizes of 1e-300 m, a yaw of
// 1e300 rad. Each is refused naming the entry ("scene.objects[1]..."), or
// planned (an action may fail as expected); never a crash, a hang or another
// exception.
TEST(PlanRequest, ExtremeSceneNumbers) {
  const MotionSetup setup = default_setup();
  MotionPlanner planner(robot());
  const auto model = pbd::test::pour_model();
  struct Edit {
    std::string what;
    std::function<void(api::SceneObjectEntry&)> edit;
  };
  const std::vector<Edit> edits = {
      {"x 10", [](api::SceneObjectEntry& o) { o.position.x() = api::kMaxSceneExtent_m; }},
      {"y -10", [](api::SceneObjectEntry& o) { o.position.y() = -api::kMaxSceneExtent_m; }},
      {"z 10", [](api::SceneObjectEntry& o) { o.position.z() = api::kMaxSceneExtent_m; }},
      {"yaw 1e300", [](api::SceneObjectEntry& o) { o.yaw = 1e300; }},
      {"size 10",
       [](api::SceneObjectEntry& o) { o.dimensions.setConstant(api::kMaxSceneExtent_m); }},
      {"size 1e-300",
       [](api::SceneObjectEntry& o) {
         o.dimensions = {1e-300, 1e-300, 1e-300};
       }},
  };
  int refused = 0;
  for (std::size_t k = 0; k < edits.size(); ++k) {
    const auto& e = edits[k];
    const std::size_t i =
        k % pour_scene().objects.size();  // each edit on another of the scene's objects
    api::SceneDescription scene = pour_scene();
    e.edit(scene.objects[i]);
    try {
      const auto r = plan_request(planner, setup, model, scene, "p");
      if (!r) {
        EXPECT_FALSE(r.error().message.empty()) << e.what << ", object " << i;
      }
    } catch (const api::InputError& err) {
      EXPECT_EQ(err.field().rfind("scene.objects[" + std::to_string(i) + "]", 0), 0u)
          << e.what << ", object " << i << ": " << err.what();
      ++refused;
    } catch (const std::exception& err) {
      ADD_FAILURE() << e.what << ", object " << i << " threw " << typeid(err).name() << ": "
                    << err.what();
    }
  }
  EXPECT_GE(refused, 1) << "a 10 m object overlaps the robot";
}

// A number of each kind (its path with the indices left out) in the pour
// model's actions, steps and attention points at 1e300 in turn (finite, so the codec reads it):
// refused naming a field of the model (never a planner-internal one such as "ik.target"), or
// planned; never a crash or another exception.
TEST(PlanRequest, ExtremeModelNumbers) {
  const MotionSetup setup = default_setup();
  MotionPlanner planner(robot());
  const nlohmann::json good = api::to_json(pbd::test::pour_model());
  std::vector<nlohmann::json::json_pointer> numbers;
  std::set<std::string> kinds;
  const std::function<void(const nlohmann::json&, const nlohmann::json::json_pointer&)> collect =
      [&](const nlohmann::json& j, const nlohmann::json::json_pointer& at) {
        const std::string kind = std::regex_replace(at.to_string(), std::regex("/[0-9]+"), "/*");
        if (j.is_number_float() && kind.rfind("/objects", 0) != 0 && kinds.insert(kind).second)
          numbers.push_back(at);
        if (j.is_object())
          for (const auto& [key, value] : j.items()) collect(value, at / key);
        if (j.is_array())
          for (std::size_t i = 0; i < j.size(); ++i) collect(j[i], at / i);
      };
  collect(good, nlohmann::json::json_pointer());
  for (const auto& at : numbers) {
    nlohmann::json j = good;
    j[at] = 1e300;
    try {
      const api::TaskModel m = api::task_model_from_json(j);
      const auto r = plan_request(planner, setup, m, pour_scene(), "p");
      if (!r) {
        EXPECT_FALSE(r.error().message.empty()) << at;
      }
    } catch (const api::InputError& err) {
      const std::string member = err.field().substr(0, err.field().find_first_of(".["));
      EXPECT_TRUE(good.contains(member)) << at << ": " << err.what();
      EXPECT_LT(std::string(err.what()).size(), 300u)
          << "numbers are printed short: " << err.what();
    } catch (const std::exception& err) {
      ADD_FAILURE() << at << " threw " << typeid(err).name() << ": " << err.what();
    }
  }
}

}  // namespace
}  // namespace pbd::planning
