// validate(): the checks of a task model that its types cannot make, for
// models read from JSON and models built in code alike.

#include <cmath>
#include <limits>
#include <set>

#include "ids.hpp"
#include "pbd/api/error.hpp"
#include "pbd/api/format.hpp"
#include "pbd/api/model_json.hpp"

namespace pbd::api {

namespace {

std::string index(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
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

// Ids unique and non-empty, histograms and CCH of the right sizes and signs.
void validate_objects(const TaskModel& m) {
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
}

// Times finite and ordered, priorities in range, object references known,
// spreads consistent.
void validate_actions(const TaskModel& m) {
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
}

// What refers to actions or objects from outside them: attention points,
// the reference object, steps, sub-skills.
void validate_references(const TaskModel& m) {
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

}  // namespace

void validate(const TaskModel& m) {
  if (m.schema_version != kTaskModelSchemaVersion) {
    throw InputError("schema_version", std::to_string(m.schema_version),
                     "expected " + std::to_string(kTaskModelSchemaVersion));
  }
  if (!detail::valid_id(m.id, 128))
    throw InputError("id", m.id, "expected 1-128 characters of A-Z a-z 0-9 . _ : -");
  if (m.version < 0) throw InputError("version", std::to_string(m.version), "expected >= 0");
  if (m.provenance.demonstration_id.empty()) {
    throw InputError("provenance.demonstration_id", "", "expected a non-empty demonstration id");
  }
  validate_objects(m);
  validate_actions(m);
  validate_references(m);
}

}  // namespace pbd::api
