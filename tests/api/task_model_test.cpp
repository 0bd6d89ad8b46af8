// Task, object and behaviour models: JSON round trips, validation errors
// that name the JSON path, priorities, time stamps.

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <functional>

#include <nlohmann/json.hpp>

#include "json_mutations.hpp"
#include "json_schema.hpp"
#include "pbd/api/error.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/api/task_model.hpp"

namespace pbd::api {
namespace {

using nlohmann::json;

TaskModel sample_model() {
  TaskModel m;
  m.id = "table-setting.demo-1";
  m.name = "table setting";
  m.provenance = {"demo-1", parse_utc("2024-05-01T12:00:00.250Z", "t"), "subject-3", "0.1.0"};
  ObjectModel plate;
  plate.id = "plate";
  plate.label = "plate";
  plate.shape_histogram = {0.9, 0.1};
  plate.shape_templates = {"plate", "cup"};
  plate.hue_histogram[3] = 1.0;
  plate.cch.palette = {Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(0.5, 0.2, 0.1)};
  plate.cch.counts = {0.5, 0.2, 0.2, 0.1};
  plate.dimensions = {0.24, 0.24, 0.02};
  ObjectModel cup = plate;
  cup.id = "cup";
  cup.label = "cup";
  m.objects = {plate, cup};

  HandAction grasp;
  grasp.time_stamp.value = {1.0, 1.5};
  grasp.action_symbol.value = ActionSymbol::kPowerGrasp;
  grasp.hand.value = ActionHand::kRight;
  grasp.position.value = {0.1, -0.2, 0.05};
  grasp.object_model.value = "plate";
  grasp.robot_grasp = RobotGrasp::kWrap;
  grasp.human_grasp = HumanGrasp::kLargeWrap;
  HandAction release = grasp;
  release.time_stamp.value = {3.0, 3.25};
  release.action_symbol.value = ActionSymbol::kRelease;
  release.position.value = {0, 0, 0.05};
  release.robot_grasp.reset();
  release.human_grasp.reset();
  release.set_priority(AttributeKind::kHand, 0);
  release.spread = ActionSpread{3, 4, 0.1, 0.05, {0.01, 0.02, 0.0}, 1.0, 0.75};
  m.actions = {grasp, release};
  m.attention_points = {{AttentionKind::kBeforeGrasp, 0.8, {0.1, -0.2, 0.1}, Hand::kRight, 0}};
  m.reference_object = "plate";
  TaskStep step;
  step.kind = StepKind::kMove;
  step.object = "plate";
  step.grasp = RobotGrasp::kWrap;
  step.grasp_symbol = ActionSymbol::kPowerGrasp;
  step.relation = {RelationKind::kCentre, std::nullopt, {0, 0, 0}, 0};
  step.actions = {0, 1};
  m.steps = {step};
  BehaviourModel b;
  b.sub_skills.push_back({SubSkillKind::kSlideTranslation, 2.0, 2.5, {1, 0, 0}, "cup", "plate", 1});
  m.behaviour = b;
  return m;
}

// The InputError field of what `f` throws; fails the test if nothing is thrown.
std::string error_field(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.field();
  }
  ADD_FAILURE() << "no InputError";
  return "";
}

TEST(TaskModelTest, Table1DefaultPriorities) {
  const HandAction a;
  EXPECT_EQ(a.priority(AttributeKind::kTimeStamp), 1);
  EXPECT_EQ(a.priority(AttributeKind::kActionSymbol), 3);
  EXPECT_EQ(a.priority(AttributeKind::kHand), 2);
  EXPECT_EQ(a.priority(AttributeKind::kPosition), 1);
  EXPECT_EQ(a.priority(AttributeKind::kObjectModel), 3);
  // §3.2: Position, then Hand, are dropped first.
  const auto order = a.drop_order();
  EXPECT_EQ(order[0], AttributeKind::kTimeStamp);
  EXPECT_EQ(order[1], AttributeKind::kPosition);
  EXPECT_EQ(order[2], AttributeKind::kHand);
}

TEST(TaskModelTest, PriorityOverride) {
  HandAction a;
  a.set_priority(AttributeKind::kPosition, 5);
  EXPECT_EQ(a.priority(AttributeKind::kPosition), 5);
  EXPECT_EQ(a.drop_order()[0], AttributeKind::kTimeStamp);
  EXPECT_EQ(a.drop_order()[1], AttributeKind::kHand);
  EXPECT_EQ(a.drop_order()[4], AttributeKind::kPosition);
  EXPECT_THROW(a.set_priority(AttributeKind::kHand, 10), InputError);
  EXPECT_THROW(a.set_priority(AttributeKind::kHand, -1), InputError);
}

TEST(TaskModelTest, NamesRoundTrip) {
  for (int i = 0; i < kActionSymbolCount; ++i) {
    const auto s = static_cast<ActionSymbol>(i);
    EXPECT_EQ(action_symbol_from_string(to_string(s)), s);
  }
  for (int i = 0; i < kRelationKindCount; ++i) {
    const auto r = static_cast<RelationKind>(i);
    EXPECT_EQ(relation_kind_from_string(to_string(r)), r);
  }
  EXPECT_FALSE(action_symbol_from_string("ok_sign"));
  EXPECT_FALSE(action_symbol_for(Gesture::kOkSign));
  EXPECT_EQ(action_symbol_for(Gesture::kPour), ActionSymbol::kPour);
  EXPECT_TRUE(involves(ActionHand::kBoth, Hand::kLeft));
  EXPECT_FALSE(involves(ActionHand::kRight, Hand::kLeft));
}

TEST(TaskModelTest, UtcTimes) {
  const auto t = parse_utc("2024-05-01T12:00:00.250Z", "t");
  EXPECT_EQ(format_utc(t), "2024-05-01T12:00:00.250Z");
  EXPECT_EQ(parse_utc("2024-05-01T14:00:00.250+02:00", "t"), t);
  EXPECT_EQ(std::chrono::duration_cast<std::chrono::seconds>(
                parse_utc("1970-01-01T00:01:00Z", "t").time_since_epoch())
                .count(),
            60);
  EXPECT_EQ(error_field([] { (void)parse_utc("yesterday", "provenance.recorded_at"); }),
            "provenance.recorded_at");
  EXPECT_THROW((void)parse_utc("2024-05-01T12:00:00", "t"), InputError);
  EXPECT_THROW((void)parse_utc("2024-13-01T12:00:00Z", "t"), InputError);
}

TEST(TaskModelJsonTest, RoundTrip) {
  const TaskModel m = sample_model();
  const json j = to_json(m);
  const TaskModel back = task_model_from_json(j);
  EXPECT_EQ(to_json(back), j);
  EXPECT_EQ(back.actions[1].priority(AttributeKind::kHand), 0);
  ASSERT_TRUE(back.actions[1].spread);
  EXPECT_EQ(back.actions[1].spread->support, 3);
  EXPECT_EQ(back.provenance.recorded_at, m.provenance.recorded_at);
  ASSERT_TRUE(back.behaviour);
  EXPECT_EQ(back.behaviour->sub_skills.at(0).kind, SubSkillKind::kSlideTranslation);
  // Through text as well: doubles survive printing.
  EXPECT_EQ(to_json(task_model_from_json_text(j.dump())), j);
}

TEST(TaskModelJsonTest, PriorityMayBeLeftOut) {
  json j = to_json(sample_model());
  j["actions"][0]["hand"].erase("priority");
  j["actions"][0]["position"].erase("priority");
  const TaskModel m = task_model_from_json(j);
  EXPECT_EQ(m.actions[0].hand.priority, 2);
  EXPECT_EQ(m.actions[0].position.priority, 1);
}

TEST(TaskModelJsonTest, ErrorsNameTheJsonPath) {
  const json good = to_json(sample_model());
  const auto field_of = [&](const std::function<void(json&)>& edit) {
    json j = good;
    edit(j);
    return error_field([&] { (void)task_model_from_json(j); });
  };
  EXPECT_EQ(field_of([](json& j) { j["actions"][1]["action_symbol"]["value"] = "juggle"; }),
            "actions[1].action_symbol.value");
  EXPECT_EQ(field_of([](json& j) { j["actions"][0]["hand"]["value"] = "third"; }),
            "actions[0].hand.value");
  EXPECT_EQ(field_of([](json& j) {
              j["actions"][0]["position"]["value"] = {1, 2};
            }),
            "actions[0].position.value");
  EXPECT_EQ(field_of([](json& j) { j["actions"][0]["position"]["value"][2] = "x"; }),
            "actions[0].position.value[2]");
  EXPECT_EQ(field_of([](json& j) { j["actions"][0]["time_stamp"].erase("value"); }),
            "actions[0].time_stamp.value");
  EXPECT_EQ(field_of([](json& j) { j["actions"][0]["hand"]["priority"] = 42; }),
            "actions[0].hand.priority");
  EXPECT_EQ(field_of([](json& j) { j["actions"][0]["object_model"]["value"] = "teapot"; }),
            "actions[0].object_model.value");
  EXPECT_EQ(field_of([](json& j) { j["actions"][0]["robot_grasp"] = "claw"; }),
            "actions[0].robot_grasp");
  EXPECT_EQ(field_of([](json& j) { j["actions"][0]["colour"] = "red"; }), "actions[0].colour");
  EXPECT_EQ(field_of([](json& j) { j["actions"][1]["time_stamp"]["value"]["stop_s"] = 2.0; }),
            "actions[1].time_stamp.value.stop_s");
  EXPECT_EQ(field_of([](json& j) {
              j["actions"][1]["time_stamp"]["value"] = {{"start_s", 0.5}, {"stop_s", 0.6}};
            }),
            "actions[1].time_stamp.value.start_s");
  EXPECT_EQ(field_of([](json& j) {
              j["objects"][1]["hue_histogram"] = json::array({1, 2});
            }),
            "objects[1].hue_histogram");
  EXPECT_EQ(field_of([](json& j) { j["objects"][1]["id"] = "plate"; }), "objects[1].id");
  EXPECT_EQ(field_of([](json& j) { j["objects"][0]["cch"]["counts"] = json::array({1}); }),
            "objects[0].cch.counts");
  EXPECT_EQ(field_of([](json& j) { j["objects"][0].erase("label"); }), "objects[0].label");
  EXPECT_EQ(field_of([](json& j) { j["steps"][0]["relation"]["kind"] = "above"; }),
            "steps[0].relation.kind");
  EXPECT_EQ(field_of([](json& j) { j["steps"][0]["relation"]["kind"] = "behind"; }),
            "steps[0].relation.reference");
  EXPECT_EQ(field_of([](json& j) { j["steps"][0]["actions"][1] = 7; }), "steps[0].actions[1]");
  EXPECT_EQ(field_of([](json& j) { j["attention_points"][0]["action_index"] = 2; }),
            "attention_points[0].action_index");
  EXPECT_EQ(field_of([](json& j) { j["attention_points"][0]["hand"] = "both"; }),
            "attention_points[0].hand");
  EXPECT_EQ(field_of([](json& j) { j["reference_object"] = "table"; }), "reference_object");
  EXPECT_EQ(field_of([](json& j) { j["provenance"]["recorded_at"] = "noon"; }),
            "provenance.recorded_at");
  EXPECT_EQ(field_of([](json& j) { j["provenance"]["demonstration_id"] = ""; }),
            "provenance.demonstration_id");
  EXPECT_EQ(field_of([](json& j) { j["id"] = "has space"; }), "id");
  EXPECT_EQ(field_of([](json& j) { j["schema_version"] = kTaskModelSchemaVersion + 1; }),
            "schema_version");
  EXPECT_EQ(field_of([](json& j) { j["schema_version"] = "1"; }), "schema_version");
  EXPECT_EQ(field_of([](json& j) { j.erase("actions"); }), "actions");
  EXPECT_EQ(field_of([](json& j) { j["behaviour"]["sub_skills"][0]["kind"] = "wiggle"; }),
            "behaviour.sub_skills[0].kind");
  EXPECT_EQ(field_of([](json& j) { j = json::array(); }), "(document)");
  EXPECT_EQ(error_field([] { (void)task_model_from_json_text("{\"id\": "); }), "(document)");
}

TEST(TaskModelJsonTest, MessageSaysWhatIsExpected) {
  json j = to_json(sample_model());
  j["actions"][0]["action_symbol"]["value"] = "juggle";
  try {
    (void)task_model_from_json(j);
    FAIL();
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("actions[0].action_symbol.value"), std::string::npos) << what;
    EXPECT_NE(what.find("juggle"), std::string::npos) << what;
    EXPECT_NE(what.find("power_grasp"), std::string::npos) << what;
  }
}

TEST(TaskModelJsonTest, PartsRoundTrip) {
  const TaskModel m = sample_model();
  EXPECT_EQ(to_json(object_model_from_json(to_json(m.objects[0]))), to_json(m.objects[0]));
  EXPECT_EQ(to_json(hand_action_from_json(to_json(m.actions[1]))), to_json(m.actions[1]));
  EXPECT_EQ(to_json(behaviour_model_from_json(to_json(*m.behaviour))), to_json(*m.behaviour));
  EXPECT_EQ(error_field([] {
              (void)hand_action_from_json(json{{"hand", 1}}, "x");
            }),
            "x.time_stamp");
}

TEST(TaskModelJsonTest, MinimalModel) {
  TaskModel m;
  m.id = "empty";
  m.provenance.demonstration_id = "demo-minimal";
  const TaskModel back = task_model_from_json(to_json(m));
  EXPECT_TRUE(back.actions.empty());
  EXPECT_FALSE(back.behaviour);
  EXPECT_FALSE(back.reference_object);
}

// The schema file and the codec agree: what the writer emits conforms, and
// structural errors the reader rejects, the schema rejects too.
TEST(TaskModelSchemaTest, WriterOutputConforms) {
  const test::JsonSchema schema(std::string(PBD_SCHEMA_DIR) + "/task_model.schema.json");
  const auto full = to_json(sample_model());
  EXPECT_EQ(schema.validate(full), std::vector<std::string>{});
  TaskModel minimal;
  minimal.id = "minimal";
  minimal.provenance.demonstration_id = "demo-minimal";
  EXPECT_EQ(schema.validate(to_json(minimal)), std::vector<std::string>{});
}

TEST(TaskModelSchemaTest, RejectsWhatTheReaderRejects) {
  const test::JsonSchema schema(std::string(PBD_SCHEMA_DIR) + "/task_model.schema.json");
  const json good = to_json(sample_model());
  const std::vector<std::function<void(json&)>> edits = {
      [](json& j) { j["actions"][1]["action_symbol"]["value"] = "juggle"; },
      [](json& j) { j["actions"][0]["hand"]["value"] = "third"; },
      [](json& j) {
        j["actions"][0]["position"]["value"] = {1, 2};
      },
      [](json& j) { j["actions"][0]["hand"]["priority"] = 42; },
      [](json& j) { j["actions"][0]["colour"] = "red"; },
      [](json& j) { j["actions"][0]["robot_grasp"] = "claw"; },
      [](json& j) {
        j["objects"][1]["hue_histogram"] = json::array({1, 2});
      },
      [](json& j) { j["objects"][0].erase("label"); },
      [](json& j) { j["steps"][0]["relation"]["kind"] = "above"; },
      [](json& j) { j["attention_points"][0]["hand"] = "both"; },
      [](json& j) { j["id"] = "has space"; },
      [](json& j) { j["schema_version"] = kTaskModelSchemaVersion + 1; },
      [](json& j) { j.erase("actions"); },
      [](json& j) { j["behaviour"]["sub_skills"][0]["kind"] = "wiggle"; },
  };
  for (std::size_t i = 0; i < edits.size(); ++i) {
    json j = good;
    edits[i](j);
    EXPECT_THROW((void)task_model_from_json(j), InputError) << i;
    EXPECT_FALSE(schema.validate(j).empty()) << "schema accepts edit " << i;
  }
}

// Seeded structural and textual mutations of a valid document: the reader
// either accepts the result (and then writes it back so that it reads again the
// same) or refuses it with an InputError naming a field. Any other exception
// (a JSON library type error, an out-of-range index) would reach a service as
// a 500 instead of a 400 naming the field.
TEST(TaskModelJsonTest, MutatedDocumentsAreReadOrRefusedByName) {
  test::JsonMutations mutations(to_json(sample_model()), 20261213);
  const auto out = test::read_mutations<InputError>(
      mutations, 3000,
      [](const std::string& input) {
        const json written = to_json(task_model_from_json_text(input));
        EXPECT_EQ(to_json(task_model_from_json(written)), written) << input;
      },
      [](const InputError& e, int trial) {
        EXPECT_FALSE(e.field().empty()) << "trial " << trial << ": " << e.what();
      });
  // Both outcomes occur: the mutations reach the reader's checks, and some are harmless.
  EXPECT_GT(out.accepted, 100);
  EXPECT_GT(out.refused, 1000);
}

}  // namespace
}  // namespace pbd::api
