#include "pbd/api/model_json.hpp"

// JSON codecs of the task, object and behaviour models (model_json.hpp);
// validate() is in model_validate.cpp.

#include <algorithm>

#include <nlohmann/json.hpp>

#include "pbd/api/json_reader.hpp"

namespace pbd::api {

using nlohmann::json;

namespace {

json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

template <class T>
json opt_name(const std::optional<T>& v) {
  return v ? json(std::string(to_string(*v))) : json(nullptr);
}
json opt_str(const std::optional<std::string>& v) { return v ? json(*v) : json(nullptr); }

ActionSymbol read_symbol(const JsonReader& in) {
  return in.name<ActionSymbol>(action_symbol_from_string, "action symbol",
                               {"power_grasp", "precision_grasp", "release", "pour", "hand_over"});
}
ActionHand read_action_hand(const JsonReader& in) {
  return in.name<ActionHand>(action_hand_from_string, "hand", {"left", "right", "both"});
}
Hand read_hand(const JsonReader& in) {
  return in.name<Hand>(
      [](std::string_view s) -> std::optional<Hand> {
        if (s == "left") return Hand::kLeft;
        if (s == "right") return Hand::kRight;
        return std::nullopt;
      },
      "hand", {"left", "right"});
}
RobotGrasp read_robot_grasp(const JsonReader& in) {
  return in.name<RobotGrasp>(robot_grasp_from_string, "robot grasp",
                             {"wrap", "precision", "sphere"});
}
HumanGrasp read_human_grasp(const JsonReader& in) {
  return in.name<HumanGrasp>(human_grasp_from_string, "human grasp",
                             {"large_wrap", "medium_wrap", "small_wrap", "thumb_index_pinch",
                              "tripod", "power_sphere", "precision_sphere"});
}

// {"value": ..., "priority": p}; priority optional (Table 1 default).
template <class T, class ReadValue>
Attribute<T> read_attribute(const JsonReader& parent, AttributeKind kind, ReadValue read_value) {
  const JsonReader in = parent.at(to_string(kind));
  in.object({"value", "priority"});
  Attribute<T> a;
  a.value = read_value(in.at("value"));
  a.priority = in.get_or("priority", default_priority(kind),
                         [](const JsonReader& p) { return p.integer(kMinPriority, kMaxPriority); });
  return a;
}

template <class T>
json attribute(const Attribute<T>& a, json value) {
  return json{{"value", std::move(value)}, {"priority", a.priority}};
}

json provenance_json(const Provenance& p) {
  return json{{"demonstration_id", p.demonstration_id},
              {"recorded_at", format_utc(p.recorded_at)},
              {"subject", p.subject},
              {"software_version", p.software_version}};
}

Provenance read_provenance(const JsonReader& in) {
  in.object({"demonstration_id", "recorded_at", "subject", "software_version"});
  Provenance p;
  p.demonstration_id = in.at("demonstration_id").string();
  const JsonReader t = in.at("recorded_at");
  p.recorded_at = parse_utc(t.string(), t.path());
  p.subject = in.at("subject").string();
  p.software_version = in.at("software_version").string();
  return p;
}

ObjectModel read_object(const JsonReader& in) {
  in.object(
      {"id", "label", "shape_histogram", "shape_templates", "hue_histogram", "cch", "dimensions"});
  ObjectModel m;
  m.id = in.at("id").string();
  m.label = in.at("label").string();
  m.shape_histogram = in.at("shape_histogram").numbers();
  for (const auto& v : in.at("shape_templates").array()) m.shape_templates.push_back(v.string());
  const auto hue = in.at("hue_histogram").numbers(kHueBins);
  std::copy(hue.begin(), hue.end(), m.hue_histogram.begin());
  const JsonReader cch = in.at("cch");
  cch.object({"palette", "counts", "max_distance_px"});
  for (const auto& c : cch.at("palette").array()) m.cch.palette.push_back(c.vec3());
  m.cch.counts = cch.at("counts").numbers();
  m.cch.max_distance_px = cch.at("max_distance_px").number();
  m.dimensions = in.at("dimensions").vec3();
  return m;
}

ActionSpread read_spread(const JsonReader& in) {
  in.object({"support", "demonstrations", "start_sd_s", "duration_sd_s", "position_sd_m",
             "hand_agreement", "object_agreement"});
  ActionSpread s;
  s.support = in.at("support").integer();
  s.demonstrations = in.at("demonstrations").integer();
  s.start_sd_s = in.at("start_sd_s").number();
  s.duration_sd_s = in.at("duration_sd_s").number();
  s.position_sd_m = in.at("position_sd_m").vec3();
  s.hand_agreement = in.at("hand_agreement").number();
  s.object_agreement = in.at("object_agreement").number();
  return s;
}

HandAction read_action(const JsonReader& in) {
  in.object({"time_stamp", "action_symbol", "hand", "position", "object_model", "robot_grasp",
             "human_grasp", "target_object", "spread"});
  HandAction a;
  a.time_stamp = read_attribute<TimeSpan>(in, AttributeKind::kTimeStamp, [](const JsonReader& v) {
    v.object({"start_s", "stop_s"});
    return TimeSpan{v.at("start_s").number(), v.at("stop_s").number()};
  });
  a.action_symbol = read_attribute<ActionSymbol>(in, AttributeKind::kActionSymbol, read_symbol);
  a.hand = read_attribute<ActionHand>(in, AttributeKind::kHand, read_action_hand);
  a.position = read_attribute<Eigen::Vector3d>(in, AttributeKind::kPosition,
                                               [](const JsonReader& v) { return v.vec3(); });
  a.object_model = read_attribute<std::optional<std::string>>(
      in, AttributeKind::kObjectModel, [](const JsonReader& v) -> std::optional<std::string> {
        if (v.raw().is_null()) return std::nullopt;
        return v.string();
      });
  if (in.has("robot_grasp")) a.robot_grasp = read_robot_grasp(in.at("robot_grasp"));
  if (in.has("human_grasp")) a.human_grasp = read_human_grasp(in.at("human_grasp"));
  a.target_object = in.optional_string("target_object");
  if (in.has("spread")) a.spread = read_spread(in.at("spread"));
  return a;
}

SubSkill read_sub_skill(const JsonReader& in) {
  in.object({"kind", "start_s", "stop_s", "direction", "moved_object", "environment_object",
             "action_index", "distance", "axis_point"});
  SubSkill s;
  s.kind = in.at("kind").name<SubSkillKind>(
      sub_skill_kind_from_string, "sub-skill",
      {"make_contact_translation", "make_contact_rotation", "slide_translation", "slide_rotation"});
  s.start_s = in.at("start_s").number();
  s.stop_s = in.at("stop_s").number();
  s.direction = in.at("direction").vec3();
  s.moved_object = in.at("moved_object").string();
  s.environment_object = in.at("environment_object").string();
  if (in.has("action_index")) s.action_index = in.at("action_index").integer();
  if (in.has("distance")) s.distance = in.at("distance").number();
  if (in.has("axis_point")) s.axis_point = in.at("axis_point").vec3();
  return s;
}

BehaviourModel read_behaviour(const JsonReader& in) {
  in.object({"sub_skills"});
  BehaviourModel b;
  for (const auto& s : in.at("sub_skills").array()) b.sub_skills.push_back(read_sub_skill(s));
  return b;
}

AttentionPoint read_ap(const JsonReader& in) {
  in.object({"kind", "stamp_s", "position", "hand", "action_index"});
  AttentionPoint p;
  p.kind = in.at("kind").name<AttentionKind>(attention_kind_from_string, "attention point kind",
                                             {"before_grasp", "segment_start", "segment_end"});
  p.stamp_s = in.at("stamp_s").number();
  p.position = in.at("position").vec3();
  p.hand = read_hand(in.at("hand"));
  p.action_index = in.at("action_index").integer();
  return p;
}

TaskStep read_step(const JsonReader& in) {
  in.object({"kind", "object", "grasp", "grasp_symbol", "relation", "actions"});
  TaskStep s;
  s.kind = in.at("kind").name<StepKind>(step_kind_from_string, "step kind",
                                        {"move", "pour", "hand_over"});
  s.object = in.at("object").string();
  if (in.has("grasp")) s.grasp = read_robot_grasp(in.at("grasp"));
  if (in.has("grasp_symbol")) s.grasp_symbol = read_symbol(in.at("grasp_symbol"));
  const JsonReader r = in.at("relation");
  r.object({"kind", "reference", "offset_m", "distance_m"});
  s.relation.kind = r.at("kind").name<RelationKind>(
      relation_kind_from_string, "relation",
      {"centre", "behind", "in_front_of", "left_of", "right_of", "on", "into"});
  s.relation.reference = r.optional_string("reference");
  s.relation.offset_m = r.at("offset_m").vec3();
  s.relation.distance_m = r.at("distance_m").number();
  for (const auto& a : in.at("actions").array()) s.actions.push_back(a.integer());
  return s;
}

// Migrations from older schema versions to kTaskModelSchemaVersion go here,
// one step at a time (v1 is the first version: nothing to migrate yet).
json migrate(json j, int from_version) {
  (void)from_version;
  return j;
}

}  // namespace

json to_json(const ObjectModel& m) {
  json palette = json::array();
  for (const auto& c : m.cch.palette) palette.push_back(vec(c));
  return json{{"id", m.id},
              {"label", m.label},
              {"shape_histogram", m.shape_histogram},
              {"shape_templates", m.shape_templates},
              {"hue_histogram", m.hue_histogram},
              {"cch",
               {{"palette", palette},
                {"counts", m.cch.counts},
                {"max_distance_px", m.cch.max_distance_px}}},
              {"dimensions", vec(m.dimensions)}};
}

json to_json(const HandAction& a) {
  json j{
      {"time_stamp", attribute(a.time_stamp, {{"start_s", a.time_stamp.value.start_s},
                                              {"stop_s", a.time_stamp.value.stop_s}})},
      {"action_symbol", attribute(a.action_symbol, std::string(to_string(a.action_symbol.value)))},
      {"hand", attribute(a.hand, std::string(to_string(a.hand.value)))},
      {"position", attribute(a.position, vec(a.position.value))},
      {"object_model", attribute(a.object_model, opt_str(a.object_model.value))},
      {"robot_grasp", opt_name(a.robot_grasp)},
      {"human_grasp", opt_name(a.human_grasp)},
      {"target_object", opt_str(a.target_object)},
      {"spread", nullptr}};
  if (a.spread) {
    const auto& s = *a.spread;
    j["spread"] = {{"support", s.support},
                   {"demonstrations", s.demonstrations},
                   {"start_sd_s", s.start_sd_s},
                   {"duration_sd_s", s.duration_sd_s},
                   {"position_sd_m", vec(s.position_sd_m)},
                   {"hand_agreement", s.hand_agreement},
                   {"object_agreement", s.object_agreement}};
  }
  return j;
}

json to_json(const BehaviourModel& b) {
  json skills = json::array();
  for (const auto& s : b.sub_skills) {
    skills.push_back({{"kind", std::string(to_string(s.kind))},
                      {"start_s", s.start_s},
                      {"stop_s", s.stop_s},
                      {"direction", vec(s.direction)},
                      {"moved_object", s.moved_object},
                      {"environment_object", s.environment_object},
                      {"action_index", s.action_index ? json(*s.action_index) : json(nullptr)},
                      {"distance", s.distance},
                      {"axis_point", vec(s.axis_point)}});
  }
  return json{{"sub_skills", skills}};
}

json to_json(const TaskModel& m) {
  json merged = json::array();
  for (const auto& p : m.merged_from) merged.push_back(provenance_json(p));
  json actions = json::array();
  for (const auto& a : m.actions) actions.push_back(to_json(a));
  json objects = json::array();
  for (const auto& o : m.objects) objects.push_back(to_json(o));
  json aps = json::array();
  for (const auto& p : m.attention_points) {
    aps.push_back({{"kind", std::string(to_string(p.kind))},
                   {"stamp_s", p.stamp_s},
                   {"position", vec(p.position)},
                   {"hand", std::string(to_string(p.hand))},
                   {"action_index", p.action_index}});
  }
  json steps = json::array();
  for (const auto& s : m.steps) {
    steps.push_back({{"kind", std::string(to_string(s.kind))},
                     {"object", s.object},
                     {"grasp", opt_name(s.grasp)},
                     {"grasp_symbol", opt_name(s.grasp_symbol)},
                     {"relation",
                      {{"kind", std::string(to_string(s.relation.kind))},
                       {"reference", opt_str(s.relation.reference)},
                       {"offset_m", vec(s.relation.offset_m)},
                       {"distance_m", s.relation.distance_m}}},
                     {"actions", s.actions}});
  }
  return json{{"schema_version", m.schema_version},
              {"id", m.id},
              {"version", m.version},
              {"name", m.name},
              {"provenance", provenance_json(m.provenance)},
              {"merged_from", merged},
              {"actions", actions},
              {"objects", objects},
              {"attention_points", aps},
              {"reference_object", opt_str(m.reference_object)},
              {"steps", steps},
              {"behaviour", m.behaviour ? to_json(*m.behaviour) : json(nullptr)}};
}

ObjectModel object_model_from_json(const json& j, const std::string& path) {
  return read_object(JsonReader(j, path));
}
HandAction hand_action_from_json(const json& j, const std::string& path) {
  return read_action(JsonReader(j, path));
}
BehaviourModel behaviour_model_from_json(const json& j, const std::string& path) {
  return read_behaviour(JsonReader(j, path));
}

TaskModel task_model_from_json(const json& doc) {
  const JsonReader version = JsonReader(doc).object().at("schema_version");
  const int schema = version.integer();
  if (schema > kTaskModelSchemaVersion) {
    version.fail("written by a newer pbd (this one reads schema versions 1 to " +
                 std::to_string(kTaskModelSchemaVersion) + ")");
  }
  if (schema < 1) version.fail("schema versions start at 1");
  const json j = schema < kTaskModelSchemaVersion ? migrate(doc, schema) : json();
  const JsonReader in(schema < kTaskModelSchemaVersion ? j : doc, "");
  in.object({"schema_version", "id", "version", "name", "provenance", "merged_from", "actions",
             "objects", "attention_points", "reference_object", "steps", "behaviour"});
  TaskModel m;
  m.schema_version = kTaskModelSchemaVersion;
  m.id = in.at("id").string();
  m.version = in.at("version").integer();
  m.name = in.at("name").string();
  m.provenance = read_provenance(in.at("provenance"));
  for (const auto& p : in.at("merged_from").array()) m.merged_from.push_back(read_provenance(p));
  for (const auto& a : in.at("actions").array()) m.actions.push_back(read_action(a));
  for (const auto& o : in.at("objects").array()) m.objects.push_back(read_object(o));
  for (const auto& p : in.at("attention_points").array()) m.attention_points.push_back(read_ap(p));
  m.reference_object = in.optional_string("reference_object");
  for (const auto& s : in.at("steps").array()) m.steps.push_back(read_step(s));
  if (in.has("behaviour")) m.behaviour = read_behaviour(in.at("behaviour"));
  validate(m);
  return m;
}

TaskModel task_model_from_json_text(const std::string& text) {
  return task_model_from_json(parse_json(text));
}

}  // namespace pbd::api
