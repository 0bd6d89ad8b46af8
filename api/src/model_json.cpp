#include "pbd/api/model_json.hpp"

#include <cctype>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <set>

#include <nlohmann/json.hpp>

#include "pbd/api/error.hpp"
#include "pbd/api/format.hpp"
#include "pbd/api/scene.hpp"

namespace pbd::api {

using nlohmann::json;

namespace {

std::string join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}
std::string index(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

std::string shown(const json& j) {
  std::string s = j.is_string() ? j.get<std::string>() : j.dump();
  if (s.size() > 80) s = s.substr(0, 77) + "...";
  return s;
}

std::string type_name(const json& j) {
  if (j.is_null()) return "null";
  if (j.is_boolean()) return "a boolean";
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_array()) return "an array";
  return "an object";
}

[[noreturn]] void fail(const std::string& path, const json& j, const std::string& reason) {
  throw InputError(path.empty() ? std::string("(document)") : path, shown(j), reason);
}

// A JSON value with its path, for reading with errors that name the path.
class In {
 public:
  In(const json& j, std::string path) : j_(j), path_(std::move(path)) {}

  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] const json& raw() const { return j_; }

  // Object with exactly the allowed keys (required ones checked by at()).
  const In& object(std::initializer_list<const char*> allowed) const {
    if (!j_.is_object()) fail(path_, j_, "expected an object, got " + type_name(j_));
    for (const auto& [k, v] : j_.items()) {
      bool ok = false;
      for (const char* a : allowed) ok = ok || k == a;
      if (!ok) fail(join(path_, k), v, "unknown field (allowed: " + list(allowed) + ")");
    }
    return *this;
  }
  [[nodiscard]] In at(const char* key) const {
    const auto it = j_.find(key);
    if (it == j_.end()) throw InputError(join(path_, key), "", "required field is missing");
    return {*it, join(path_, key)};
  }
  [[nodiscard]] bool has(const char* key) const {
    return j_.contains(key) && !j_.at(key).is_null();
  }
  [[nodiscard]] std::vector<In> array(std::optional<std::size_t> size = std::nullopt) const {
    if (!j_.is_array()) fail(path_, j_, "expected an array, got " + type_name(j_));
    if (size && j_.size() != *size) {
      fail(path_, j_,
           "expected " + std::to_string(*size) + " elements, got " + std::to_string(j_.size()));
    }
    std::vector<In> out;
    out.reserve(j_.size());
    for (std::size_t i = 0; i < j_.size(); ++i) out.emplace_back(j_[i], index(path_, i));
    return out;
  }
  [[nodiscard]] double number() const {
    if (!j_.is_number()) fail(path_, j_, "expected a number, got " + type_name(j_));
    const double v = j_.get<double>();
    if (!std::isfinite(v)) fail(path_, j_, "expected a finite number");
    return v;
  }
  [[nodiscard]] int integer() const {
    if (!j_.is_number_integer()) fail(path_, j_, "expected an integer, got " + type_name(j_));
    const auto v = j_.get<long long>();
    if (v < -2147483648LL || v > 2147483647LL) fail(path_, j_, "integer out of range");
    return static_cast<int>(v);
  }
  [[nodiscard]] std::string string() const {
    if (!j_.is_string()) fail(path_, j_, "expected a string, got " + type_name(j_));
    return j_.get<std::string>();
  }
  [[nodiscard]] Eigen::Vector3d vec3() const {
    const auto a = array(3);
    return {a[0].number(), a[1].number(), a[2].number()};
  }
  template <class E, class Parse>
  [[nodiscard]] E name(Parse parse, const char* what,
                       std::initializer_list<std::string_view> names) const {
    const std::string s = string();
    const auto v = parse(s);
    if (!v) {
      std::string all;
      for (auto n : names) all += (all.empty() ? "" : ", ") + std::string(n);
      fail(path_, j_, std::string("unknown ") + what + " (expected one of: " + all + ")");
    }
    return *v;
  }

 private:
  static std::string list(std::initializer_list<const char*> allowed) {
    std::string s;
    for (const char* a : allowed) s += (s.empty() ? "" : ", ") + std::string(a);
    return s;
  }
  const json& j_;
  std::string path_;
};

json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

template <class T>
json opt_name(const std::optional<T>& v) {
  return v ? json(std::string(to_string(*v))) : json(nullptr);
}
json opt_str(const std::optional<std::string>& v) { return v ? json(*v) : json(nullptr); }

ActionSymbol read_symbol(const In& in) {
  return in.name<ActionSymbol>(action_symbol_from_string, "action symbol",
                               {"power_grasp", "precision_grasp", "release", "pour", "hand_over"});
}
ActionHand read_action_hand(const In& in) {
  return in.name<ActionHand>(action_hand_from_string, "hand", {"left", "right", "both"});
}
Hand read_hand(const In& in) {
  return in.name<Hand>(
      [](std::string_view s) -> std::optional<Hand> {
        if (s == "left") return Hand::kLeft;
        if (s == "right") return Hand::kRight;
        return std::nullopt;
      },
      "hand", {"left", "right"});
}
RobotGrasp read_robot_grasp(const In& in) {
  return in.name<RobotGrasp>(robot_grasp_from_string, "robot grasp",
                             {"wrap", "precision", "sphere"});
}
HumanGrasp read_human_grasp(const In& in) {
  return in.name<HumanGrasp>(human_grasp_from_string, "human grasp",
                             {"large_wrap", "medium_wrap", "small_wrap", "thumb_index_pinch",
                              "tripod", "power_sphere", "precision_sphere"});
}
std::optional<std::string> read_opt_str(const In& in, const char* key) {
  if (!in.has(key)) return std::nullopt;
  return in.at(key).string();
}

// {"value": ..., "priority": p}; priority optional (Table 1 default).
template <class T, class ReadValue>
Attribute<T> read_attribute(const In& parent, AttributeKind kind, ReadValue read_value) {
  const In in = parent.at(std::string(to_string(kind)).c_str());
  in.object({"value", "priority"});
  Attribute<T> a;
  a.value = read_value(in.at("value"));
  a.priority = default_priority(kind);
  if (in.has("priority")) {
    const In p = in.at("priority");
    a.priority = p.integer();
    if (a.priority < kMinPriority || a.priority > kMaxPriority) {
      fail(p.path(), p.raw(),
           "priority must be in [" + std::to_string(kMinPriority) + ", " +
               std::to_string(kMaxPriority) + "]");
    }
  }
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

Provenance read_provenance(const In& in) {
  in.object({"demonstration_id", "recorded_at", "subject", "software_version"});
  Provenance p;
  p.demonstration_id = in.at("demonstration_id").string();
  const In t = in.at("recorded_at");
  p.recorded_at = parse_utc(t.string(), t.path());
  p.subject = in.at("subject").string();
  p.software_version = in.at("software_version").string();
  return p;
}

ObjectModel read_object(const In& in) {
  in.object(
      {"id", "label", "shape_histogram", "shape_templates", "hue_histogram", "cch", "dimensions"});
  ObjectModel m;
  m.id = in.at("id").string();
  m.label = in.at("label").string();
  for (const auto& v : in.at("shape_histogram").array()) m.shape_histogram.push_back(v.number());
  for (const auto& v : in.at("shape_templates").array()) m.shape_templates.push_back(v.string());
  const auto hue = in.at("hue_histogram").array(kHueBins);
  for (std::size_t i = 0; i < hue.size(); ++i) m.hue_histogram[i] = hue[i].number();
  const In cch = in.at("cch");
  cch.object({"palette", "counts", "max_distance_px"});
  for (const auto& c : cch.at("palette").array()) m.cch.palette.push_back(c.vec3());
  for (const auto& c : cch.at("counts").array()) m.cch.counts.push_back(c.number());
  m.cch.max_distance_px = cch.at("max_distance_px").number();
  m.dimensions = in.at("dimensions").vec3();
  return m;
}

ActionSpread read_spread(const In& in) {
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

HandAction read_action(const In& in) {
  in.object({"time_stamp", "action_symbol", "hand", "position", "object_model", "robot_grasp",
             "human_grasp", "target_object", "spread"});
  HandAction a;
  a.time_stamp = read_attribute<TimeSpan>(in, AttributeKind::kTimeStamp, [](const In& v) {
    v.object({"start_s", "stop_s"});
    return TimeSpan{v.at("start_s").number(), v.at("stop_s").number()};
  });
  a.action_symbol = read_attribute<ActionSymbol>(in, AttributeKind::kActionSymbol, read_symbol);
  a.hand = read_attribute<ActionHand>(in, AttributeKind::kHand, read_action_hand);
  a.position = read_attribute<Eigen::Vector3d>(in, AttributeKind::kPosition,
                                               [](const In& v) { return v.vec3(); });
  a.object_model = read_attribute<std::optional<std::string>>(
      in, AttributeKind::kObjectModel, [](const In& v) -> std::optional<std::string> {
        if (v.raw().is_null()) return std::nullopt;
        return v.string();
      });
  if (in.has("robot_grasp")) a.robot_grasp = read_robot_grasp(in.at("robot_grasp"));
  if (in.has("human_grasp")) a.human_grasp = read_human_grasp(in.at("human_grasp"));
  a.target_object = read_opt_str(in, "target_object");
  if (in.has("spread")) a.spread = read_spread(in.at("spread"));
  return a;
}

SubSkill read_sub_skill(const In& in) {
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

BehaviourModel read_behaviour(const In& in) {
  in.object({"sub_skills"});
  BehaviourModel b;
  for (const auto& s : in.at("sub_skills").array()) b.sub_skills.push_back(read_sub_skill(s));
  return b;
}

AttentionPoint read_ap(const In& in) {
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

TaskStep read_step(const In& in) {
  in.object({"kind", "object", "grasp", "grasp_symbol", "relation", "actions"});
  TaskStep s;
  s.kind = in.at("kind").name<StepKind>(step_kind_from_string, "step kind",
                                        {"move", "pour", "hand_over"});
  s.object = in.at("object").string();
  if (in.has("grasp")) s.grasp = read_robot_grasp(in.at("grasp"));
  if (in.has("grasp_symbol")) s.grasp_symbol = read_symbol(in.at("grasp_symbol"));
  const In r = in.at("relation");
  r.object({"kind", "reference", "offset_m", "distance_m"});
  s.relation.kind = r.at("kind").name<RelationKind>(
      relation_kind_from_string, "relation",
      {"centre", "behind", "in_front_of", "left_of", "right_of", "on", "into"});
  s.relation.reference = read_opt_str(r, "reference");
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

bool valid_id(const std::string& id) {
  if (id.empty() || id.size() > 128) return false;
  for (const char c : id) {
    const bool ok =
        std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == ':' || c == '-';
    if (!ok) return false;
  }
  return true;
}

void check_finite(const Eigen::Vector3d& v, const std::string& field) {
  if (!v.allFinite()) throw InputError(field, "non-finite", "expected finite numbers");
}

void check_object_ref(const TaskModel& m, const std::string& ref, const std::string& field) {
  if (m.find_object(ref) == nullptr) {
    throw InputError(field, ref, "no object with this id in objects (a missing object model)");
  }
}

void check_priority(int p, const std::string& field) {
  if (p < kMinPriority || p > kMaxPriority) {
    throw InputError(field, std::to_string(p),
                     "priority must be in [" + std::to_string(kMinPriority) + ", " +
                         std::to_string(kMaxPriority) + "]");
  }
}

void check_unit_interval(double v, const std::string& field) {
  if (!(v >= 0 && v <= 1))
    throw InputError(field, format_number("%g", v), "expected a fraction in [0, 1]");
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
  return read_object(In(j, path));
}
HandAction hand_action_from_json(const json& j, const std::string& path) {
  return read_action(In(j, path));
}
BehaviourModel behaviour_model_from_json(const json& j, const std::string& path) {
  return read_behaviour(In(j, path));
}

TaskModel task_model_from_json(const json& doc) {
  const In top(doc, "");
  if (!doc.is_object()) fail("", doc, "expected a task model object, got " + type_name(doc));
  const int schema = top.at("schema_version").integer();
  if (schema > kTaskModelSchemaVersion) {
    fail("schema_version", doc.at("schema_version"),
         "written by a newer pbd (this one reads schema versions 1 to " +
             std::to_string(kTaskModelSchemaVersion) + ")");
  }
  if (schema < 1) fail("schema_version", doc.at("schema_version"), "schema versions start at 1");
  const json j = schema < kTaskModelSchemaVersion ? migrate(doc, schema) : json();
  const In in(schema < kTaskModelSchemaVersion ? j : doc, "");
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
  m.reference_object = read_opt_str(in, "reference_object");
  for (const auto& s : in.at("steps").array()) m.steps.push_back(read_step(s));
  if (in.has("behaviour")) m.behaviour = read_behaviour(in.at("behaviour"));
  validate(m);
  return m;
}

TaskModel task_model_from_json_text(const std::string& text) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError("(document)", text.substr(0, 40), std::string("not JSON: ") + e.what());
  }
  return task_model_from_json(j);
}

void validate(const TaskModel& m) {
  if (m.schema_version != kTaskModelSchemaVersion) {
    throw InputError("schema_version", std::to_string(m.schema_version),
                     "expected " + std::to_string(kTaskModelSchemaVersion));
  }
  if (!valid_id(m.id))
    throw InputError("id", m.id, "expected 1-128 characters of A-Z a-z 0-9 . _ : -");
  if (m.version < 0) throw InputError("version", std::to_string(m.version), "expected >= 0");
  if (m.provenance.demonstration_id.empty()) {
    throw InputError("provenance.demonstration_id", "", "expected a non-empty demonstration id");
  }
  std::set<std::string> ids;
  for (std::size_t i = 0; i < m.objects.size(); ++i) {
    const auto& o = m.objects[i];
    const std::string p = index("objects", i);
    if (o.id.empty()) throw InputError(p + ".id", "", "expected a non-empty object id");
    if (!ids.insert(o.id).second) throw InputError(p + ".id", o.id, "duplicate object id");
    if (o.shape_histogram.size() != o.shape_templates.size()) {
      throw InputError(p + ".shape_templates", std::to_string(o.shape_templates.size()),
                       "expected one template name per shape histogram bin (" +
                           std::to_string(o.shape_histogram.size()) + ")");
    }
    for (std::size_t k = 0; k < o.shape_histogram.size(); ++k) {
      if (!std::isfinite(o.shape_histogram[k]))
        throw InputError(index(p + ".shape_histogram", k), "", "non-finite");
    }
    for (std::size_t k = 0; k < o.hue_histogram.size(); ++k) {
      if (!(o.hue_histogram[k] >= 0)) {
        throw InputError(index(p + ".hue_histogram", k), format_number("%g", o.hue_histogram[k]),
                         "expected >= 0");
      }
    }
    const std::size_t n = o.cch.palette.size();
    if (!o.cch.counts.empty() && o.cch.counts.size() != n * n) {
      throw InputError(p + ".cch.counts", std::to_string(o.cch.counts.size()) + " values",
                       "expected palette size squared (" + std::to_string(n * n) + ") values");
    }
    for (std::size_t k = 0; k < o.cch.counts.size(); ++k) {
      if (!(o.cch.counts[k] >= 0))
        throw InputError(index(p + ".cch.counts", k), format_number("%g", o.cch.counts[k]),
                         "expected >= 0");
    }
    if (!(o.cch.max_distance_px > 0)) {
      throw InputError(p + ".cch.max_distance_px", format_number("%g", o.cch.max_distance_px),
                       "expected > 0");
    }
    check_finite(o.dimensions, p + ".dimensions");
    if ((o.dimensions.array() < 0).any())
      throw InputError(p + ".dimensions", "negative", "expected sizes >= 0");
  }
  double last_start = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < m.actions.size(); ++i) {
    const auto& a = m.actions[i];
    const std::string p = index("actions", i);
    const auto& t = a.time_stamp.value;
    if (!std::isfinite(t.start_s) || !std::isfinite(t.stop_s)) {
      throw InputError(p + ".time_stamp.value", "non-finite", "expected finite times");
    }
    if (t.stop_s < t.start_s) {
      throw InputError(p + ".time_stamp.value.stop_s", format_number("%g", t.stop_s),
                       "stop before start (" + format_number("%g", t.start_s) + ")");
    }
    if (t.start_s < last_start) {
      throw InputError(p + ".time_stamp.value.start_s", format_number("%g", t.start_s),
                       "actions must be ordered by start time (previous starts at " +
                           format_number("%g", last_start) + ")");
    }
    last_start = t.start_s;
    for (int k = 0; k < kAttributeKindCount; ++k) {
      const auto kind = static_cast<AttributeKind>(k);
      check_priority(a.priority(kind), p + "." + std::string(to_string(kind)) + ".priority");
    }
    check_finite(a.position.value, p + ".position.value");
    if (a.object_model.value) check_object_ref(m, *a.object_model.value, p + ".object_model.value");
    if (a.target_object) check_object_ref(m, *a.target_object, p + ".target_object");
    if (a.spread) {
      const auto& s = *a.spread;
      if (s.demonstrations < 1)
        throw InputError(p + ".spread.demonstrations", std::to_string(s.demonstrations),
                         "expected >= 1");
      if (s.support < 1 || s.support > s.demonstrations) {
        throw InputError(p + ".spread.support", std::to_string(s.support),
                         "expected 1..demonstrations");
      }
      check_finite(s.position_sd_m, p + ".spread.position_sd_m");
      check_unit_interval(s.hand_agreement, p + ".spread.hand_agreement");
      check_unit_interval(s.object_agreement, p + ".spread.object_agreement");
    }
  }
  const int n_actions = static_cast<int>(m.actions.size());
  for (std::size_t i = 0; i < m.attention_points.size(); ++i) {
    const auto& ap = m.attention_points[i];
    const std::string p = index("attention_points", i);
    if (ap.action_index < 0 || ap.action_index >= n_actions) {
      throw InputError(p + ".action_index", std::to_string(ap.action_index),
                       "expected an index into actions (0.." + std::to_string(n_actions - 1) + ")");
    }
    if (!std::isfinite(ap.stamp_s))
      throw InputError(p + ".stamp_s", "non-finite", "expected a finite time");
    check_finite(ap.position, p + ".position");
  }
  if (m.reference_object) check_object_ref(m, *m.reference_object, "reference_object");
  for (std::size_t i = 0; i < m.steps.size(); ++i) {
    const auto& s = m.steps[i];
    const std::string p = index("steps", i);
    if (!s.object.empty()) check_object_ref(m, s.object, p + ".object");
    if (s.relation.reference) check_object_ref(m, *s.relation.reference, p + ".relation.reference");
    if (s.relation.kind != RelationKind::kCentre && !s.relation.reference) {
      throw InputError(p + ".relation.reference", "null",
                       "a relation other than centre needs a reference object");
    }
    if (s.grasp_symbol && !is_grasp(*s.grasp_symbol)) {
      throw InputError(p + ".grasp_symbol", std::string(to_string(*s.grasp_symbol)),
                       "expected power_grasp or precision_grasp");
    }
    check_finite(s.relation.offset_m, p + ".relation.offset_m");
    for (std::size_t k = 0; k < s.actions.size(); ++k) {
      if (s.actions[k] < 0 || s.actions[k] >= n_actions) {
        throw InputError(index(p + ".actions", k), std::to_string(s.actions[k]),
                         "expected an index into actions");
      }
    }
  }
  if (m.behaviour) {
    for (std::size_t i = 0; i < m.behaviour->sub_skills.size(); ++i) {
      const auto& s = m.behaviour->sub_skills[i];
      const std::string p = index("behaviour.sub_skills", i);
      if (s.stop_s < s.start_s)
        throw InputError(p + ".stop_s", format_number("%g", s.stop_s), "stop before start");
      check_finite(s.direction, p + ".direction");
      check_finite(s.axis_point, p + ".axis_point");
      if (!(s.distance >= 0))
        throw InputError(p + ".distance", format_number("%g", s.distance), "expected >= 0");
      if (s.action_index && (*s.action_index < 0 || *s.action_index >= n_actions)) {
        throw InputError(p + ".action_index", std::to_string(*s.action_index),
                         "expected an index into actions");
      }
    }
  }
}

// ---------------------------------------------------------------- scene
// Here rather than in a file of its own because it reads with the same
// path-tracking helpers (In) as the models.

json to_json(const SceneDescription& s) {
  json objects = json::array();
  for (const auto& o : s.objects) {
    objects.push_back({{"id", o.id},
                       {"label", o.label},
                       {"position", vec(o.position)},
                       {"yaw", o.yaw},
                       {"dimensions", vec(o.dimensions)},
                       {"hue_histogram", o.hue_histogram}});
  }
  return {{"objects", objects},
          {"octomap_path", s.octomap_path},
          {"revision", s.revision},
          {"stamp_s", s.stamp_s}};
}

SceneDescription scene_from_json(const json& j, const std::string& path) {
  const In in(j, path);
  in.object({"objects", "octomap_path", "revision", "stamp_s"});
  SceneDescription s;
  std::set<std::string> ids;
  for (const auto& oi : in.at("objects").array()) {
    oi.object({"id", "label", "position", "yaw", "dimensions", "hue_histogram"});
    SceneObjectEntry o;
    const In id = oi.at("id");
    o.id = id.string();
    if (!valid_id(o.id) || o.id.size() > 64)
      fail(id.path(), id.raw(), "expected 1-64 characters of [A-Za-z0-9_.:-]");
    if (!ids.insert(o.id).second) fail(id.path(), id.raw(), "duplicate object id");
    const In label = oi.at("label");
    o.label = label.string();
    if (o.label.empty())
      fail(label.path(), label.raw(), "expected a catalogue name or \"unknown\"");
    const auto within_extent = [](const In& v) {
      const Eigen::Vector3d xyz = v.vec3();
      const auto xyz_in = v.array(3);
      for (int k = 0; k < 3; ++k) {
        if (std::abs(xyz[k]) > kMaxSceneExtent_m) {
          fail(xyz_in[static_cast<std::size_t>(k)].path(),
               xyz_in[static_cast<std::size_t>(k)].raw(),
               "expected a value within ±" + format_number("%g", kMaxSceneExtent_m) +
                   " m (the table frame's extent)");
        }
      }
      return xyz;
    };
    o.position = within_extent(oi.at("position"));
    if (oi.has("yaw")) o.yaw = oi.at("yaw").number();
    if (oi.has("dimensions")) {
      const In d = oi.at("dimensions");
      o.dimensions = within_extent(d);
      if ((o.dimensions.array() < 0).any()) fail(d.path(), d.raw(), "expected dimensions >= 0");
    }
    if (oi.has("hue_histogram")) {
      const auto hue = oi.at("hue_histogram").array(kHueBins);
      for (std::size_t i = 0; i < hue.size(); ++i) {
        o.hue_histogram[i] = hue[i].number();
        if (o.hue_histogram[i] < 0 || o.hue_histogram[i] > 1)
          fail(hue[i].path(), hue[i].raw(), "expected a value in [0, 1]");
      }
    }
    s.objects.push_back(std::move(o));
  }
  if (in.has("octomap_path")) s.octomap_path = in.at("octomap_path").string();
  if (in.has("revision")) {
    const In r = in.at("revision");
    if (!r.raw().is_number_unsigned() &&
        !(r.raw().is_number_integer() && r.raw().get<long long>() >= 0)) {
      fail(r.path(), r.raw(), "expected an integer >= 0");
    }
    s.revision = r.raw().get<std::uint64_t>();
  }
  if (in.has("stamp_s")) s.stamp_s = in.at("stamp_s").number();
  return s;
}

json to_json(const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.linear());
  return {{"translation", vec(pose.translation())},
          {"rotation_xyzw", json::array({q.x(), q.y(), q.z(), q.w()})}};
}

Eigen::Isometry3d pose_from_json(const json& j, const std::string& path) {
  const In in(j, path);
  in.object({"translation", "rotation_xyzw"});
  const auto r = in.at("rotation_xyzw").array(4);
  Eigen::Quaterniond q(r[3].number(), r[0].number(), r[1].number(), r[2].number());
  if (std::abs(q.norm() - 1.0) > 1e-3)
    fail(join(path, "rotation_xyzw"), j.at("rotation_xyzw"), "expected a unit quaternion");
  q.normalize();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = q.toRotationMatrix();
  pose.translation() = in.at("translation").vec3();
  return pose;
}

namespace {

json camera_json(const PinholeCamera& c) {
  return {{"width", c.width}, {"height", c.height}, {"fx", c.fx},
          {"fy", c.fy},       {"cx", c.cx},         {"cy", c.cy}};
}

PinholeCamera read_camera(const In& in) {
  in.object({"width", "height", "fx", "fy", "cx", "cy"});
  PinholeCamera c;
  const auto positive_int = [&](const char* key) {
    const In v = in.at(key);
    const int x = v.integer();
    if (x <= 0) fail(v.path(), v.raw(), "expected a positive number of pixels");
    return x;
  };
  const auto positive = [&](const char* key) {
    const In v = in.at(key);
    const double x = v.number();
    if (x <= 0) fail(v.path(), v.raw(), "expected a positive focal length");
    return x;
  };
  c.width = positive_int("width");
  c.height = positive_int("height");
  c.fx = positive("fx");
  c.fy = positive("fy");
  c.cx = in.at("cx").number();
  c.cy = in.at("cy").number();
  return c;
}

}  // namespace

json to_json(const StereoRig& rig) {
  return {{"left", camera_json(rig.left)},
          {"right", camera_json(rig.right)},
          {"left_from_right", to_json(rig.left_from_right)},
          {"table_from_left", to_json(rig.table_from_left)}};
}

StereoRig stereo_rig_from_json(const json& j, const std::string& path) {
  const In in(j, path);
  in.object({"left", "right", "left_from_right", "table_from_left"});
  StereoRig rig;
  rig.left = read_camera(in.at("left"));
  rig.right = read_camera(in.at("right"));
  rig.left_from_right =
      pose_from_json(in.at("left_from_right").raw(), join(path, "left_from_right"));
  rig.table_from_left =
      pose_from_json(in.at("table_from_left").raw(), join(path, "table_from_left"));
  if (rig.baseline_m() <= 0)
    fail(join(path, "left_from_right"), j.at("left_from_right"), "expected a non-zero baseline");
  return rig;
}

}  // namespace pbd::api
