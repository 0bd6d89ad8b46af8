#include "pbd/learning/tasks/abstraction.hpp"

#include <algorithm>
#include <cmath>

#include "pbd/learning/tasks/rough_model.hpp"

namespace pbd::learning {

using api::ActionSymbol;
using api::RelationKind;
using api::StepKind;
using api::TaskStep;

api::RelationKind classify_placement(const Eigen::Vector3d& placement,
                                     const Eigen::Vector3d& reference,
                                     const Eigen::Vector3d& reference_dimensions,
                                     const AbstractionOptions& o) {
  const Eigen::Vector3d d = placement - reference;
  const double half_x = std::max(o.footprint_m, 0.5 * reference_dimensions.x());
  const double half_y = std::max(o.footprint_m, 0.5 * reference_dimensions.y());
  if (std::abs(d.x()) <= half_x && std::abs(d.y()) <= half_y) {
    return d.z() >= o.stack_height_m ? RelationKind::kOn : RelationKind::kInto;
  }
  if (std::abs(d.y()) >= std::abs(d.x()))
    return d.y() > 0 ? RelationKind::kBehind : RelationKind::kInFrontOf;
  return d.x() > 0 ? RelationKind::kRightOf : RelationKind::kLeftOf;
}

void abstract_task(api::TaskModel& model, const AbstractionOptions& options) {
  model.steps.clear();
  model.reference_object.reset();
  const auto hands = acting_hands(model);
  struct Open {
    int grasp = -1;
    bool poured = false;
  };
  std::array<Open, 2> open;
  struct Built {
    TaskStep step;
    Eigen::Vector3d placement = Eigen::Vector3d::Zero();
  };
  std::vector<Built> built;
  const auto object_of = [&](int i) {
    const auto& o = model.actions[static_cast<std::size_t>(i)].object_model.value;
    return o ? *o : std::string();
  };
  for (std::size_t i = 0; i < model.actions.size(); ++i) {
    const auto& a = model.actions[i];
    const int idx = static_cast<int>(i);
    auto& mine = open[static_cast<std::size_t>(hands[i])];
    const ActionSymbol s = a.action_symbol.value;
    if (s == ActionSymbol::kPour) {
      Built b;
      b.step.kind = StepKind::kPour;
      b.step.object = object_of(idx);
      b.step.grasp = a.robot_grasp;
      b.step.grasp_symbol = ActionSymbol::kPowerGrasp;  // a pour closes the hand (cls roll)
      if (mine.grasp >= 0) b.step.actions.push_back(mine.grasp);
      b.step.actions.push_back(idx);
      b.step.relation.kind = RelationKind::kInto;
      b.step.relation.reference = a.target_object;
      b.placement = a.position.value;
      built.push_back(b);
      mine = {mine.grasp >= 0 ? mine.grasp : idx, true};
    } else if (s == ActionSymbol::kHandOver) {
      Built b;
      b.step.kind = StepKind::kHandOver;
      b.step.object = object_of(idx);
      b.step.actions = {idx};
      b.placement = a.position.value;
      built.push_back(b);
      mine = {};
    } else if (api::is_grasp(s)) {
      mine = {idx, false};
    } else if (s == ActionSymbol::kRelease && mine.grasp >= 0) {
      if (!mine.poured) {
        const auto& g = model.actions[static_cast<std::size_t>(mine.grasp)];
        Built b;
        b.step.kind = StepKind::kMove;
        b.step.object = object_of(mine.grasp).empty() ? object_of(idx) : object_of(mine.grasp);
        b.step.grasp = g.robot_grasp;
        if (api::is_grasp(g.action_symbol.value)) b.step.grasp_symbol = g.action_symbol.value;
        b.step.actions = {mine.grasp, idx};
        b.placement = a.position.value;
        built.push_back(b);
      }
      mine = {};
    }
  }
  // Steps in the order their objects were taken.
  std::stable_sort(built.begin(), built.end(), [](const Built& x, const Built& y) {
    return x.step.actions.front() < y.step.actions.front();
  });
  // The reference: the first object moved (Table I's "to center").
  const Built* ref = nullptr;
  for (const auto& b : built) {
    if (b.step.kind == StepKind::kMove && !b.step.object.empty()) {
      ref = &b;
      break;
    }
  }
  Eigen::Vector3d ref_dims = Eigen::Vector3d::Zero();
  if (ref != nullptr) {
    model.reference_object = ref->step.object;
    if (const auto* o = model.find_object(ref->step.object)) ref_dims = o->dimensions;
  }
  for (auto& b : built) {
    auto& r = b.step.relation;
    if (b.step.kind == StepKind::kMove) {
      if (ref == nullptr || &b == ref || b.step.object.empty() ||
          b.step.object == ref->step.object) {
        r.kind = RelationKind::kCentre;
        r.reference.reset();
        r.offset_m = Eigen::Vector3d(b.placement.x(), b.placement.y(), 0);
      } else {
        r.kind = classify_placement(b.placement, ref->placement, ref_dims, options);
        r.reference = ref->step.object;
        r.offset_m = b.placement - ref->placement;
      }
    } else if (b.step.kind == StepKind::kPour) {
      if (!r.reference && ref != nullptr && ref->step.object != b.step.object)
        r.reference = ref->step.object;
      const Built* target = nullptr;
      for (const auto& c : built) {
        if (r.reference && c.step.kind == StepKind::kMove && c.step.object == *r.reference)
          target = &c;
      }
      r.offset_m = target != nullptr ? Eigen::Vector3d(b.placement - target->placement)
                                     : Eigen::Vector3d::Zero();
      if (!r.reference) r.kind = RelationKind::kCentre;
    }
    r.distance_m = r.offset_m.head<2>().norm();
    model.steps.push_back(b.step);
  }
}

namespace {

std::string label_of(const api::TaskModel& m, const std::string& id) {
  if (id.empty()) return "object";
  const auto* o = m.find_object(id);
  return o != nullptr && !o->label.empty() ? o->label : id;
}

std::string relation_words(RelationKind k) {
  switch (k) {
    case RelationKind::kCentre:
      return "to the centre";
    case RelationKind::kBehind:
      return "behind";
    case RelationKind::kInFrontOf:
      return "in front of";
    case RelationKind::kLeftOf:
      return "to the left of";
    case RelationKind::kRightOf:
      return "to the right of";
    case RelationKind::kOn:
      return "on";
    case RelationKind::kInto:
      return "into";
  }
  return "";
}

}  // namespace

std::string describe(const TaskStep& step, const api::TaskModel& model) {
  const std::string object = label_of(model, step.object);
  std::string grasp;
  if (step.grasp) {
    grasp = std::string(api::to_string(*step.grasp)) + " grasp";
  } else if (step.grasp_symbol) {
    grasp = *step.grasp_symbol == ActionSymbol::kPowerGrasp ? "power grasp" : "precision grasp";
  }
  const auto& r = step.relation;
  switch (step.kind) {
    case StepKind::kMove: {
      std::string s = "Move " + object + (grasp.empty() ? "" : " with " + grasp);
      if (r.kind == RelationKind::kCentre) return s + " " + relation_words(r.kind);
      return s + ", " + relation_words(r.kind) + " " +
             (r.reference ? label_of(model, *r.reference) : "object");
    }
    case StepKind::kPour:
      return "Pour " + object + (r.reference ? " into " + label_of(model, *r.reference) : "");
    case StepKind::kHandOver:
      return "Hand over " + object;
  }
  return "";
}

std::vector<std::string> describe(const api::TaskModel& model) {
  std::vector<std::string> lines;
  for (std::size_t i = 0; i < model.steps.size(); ++i) {
    lines.push_back(std::to_string(i + 1) + ". " + describe(model.steps[i], model));
  }
  return lines;
}

}  // namespace pbd::learning
