// plan_task(): the task's input checked, then each action planned in order
// by the planner of its kind (take() and grasp() here, the others in
// release.cpp, pour.cpp and hand_over.cpp) on one Work.

#include <algorithm>

#include "pbd/planning/error/error.hpp"
#include "task_work.hpp"

namespace pbd::planning {

std::string_view to_string(MotionKind k) noexcept {
  switch (k) {
    case MotionKind::kApproach:
      return "approach";
    case MotionKind::kGrasp:
      return "grasp";
    case MotionKind::kLift:
      return "lift";
    case MotionKind::kTransport:
      return "transport";
    case MotionKind::kPlace:
      return "place";
    case MotionKind::kRelease:
      return "release";
    case MotionKind::kRetreat:
      return "retreat";
    case MotionKind::kPour:
      return "pour";
    case MotionKind::kHandOver:
      return "hand_over";
    case MotionKind::kGuardedMove:
      return "guarded_move";
  }
  return "unknown";
}

namespace task_detail {

const std::string& bound(const ObjectBinding& b, const Scene& scene, const std::string& model_id,
                         const std::string& field) {
  const auto it = b.find(model_id);
  if (it == b.end())
    throw PlanningError(ErrorKind::kUnknownObject, field, model_id,
                        "no scene object is bound to this object model");
  if (!scene.has_object(it->second))
    throw PlanningError(ErrorKind::kUnknownObject, field, it->second,
                        "the object bound to model '" + model_id + "' is not in the scene");
  return it->second;
}

std::string action_object(const Work& w, const ObjectBinding& binding, int i,
                          const api::HandAction& a) {
  if (a.object_model.value)
    return bound(binding, w.scene, *a.object_model.value,
                 "action[" + std::to_string(i) + "].object_model");
  const api::Hand wanted =
      a.hand.value == api::ActionHand::kLeft ? api::Hand::kLeft : api::Hand::kRight;
  const auto it = w.holding.find(wanted);
  return it == w.holding.end() ? std::string() : it->second;
}

std::optional<api::Hand> take(Work& w, int i, const api::HandAction& a, const std::string& obj,
                              ActionReport& rep) {
  GraspActionOptions go = w.o->grasp;
  go.planner = w.planner_options();
  go.holding = w.holding;
  api::HandAction as_grasp = a;
  if (!api::is_grasp(as_grasp.action_symbol.value))
    as_grasp.action_symbol.value = api::ActionSymbol::kPowerGrasp;
  const Eigen::Vector3d stood = w.table->inverse() * w.scene.object(obj).pose.translation();
  const auto r = plan_grasp_action(*w.planner, *w.m, w.scene, as_grasp, obj, *w.table, w.q, go);
  if (!r) {
    for (const auto& d : r.error().dropped) rep.dropped.push_back(d);
    rep.explanation = r.error().reason + ".";
    return std::nullopt;
  }
  const GraspActionPlan& g = r.value();
  w.add(MotionKind::kApproach, i, g.hand, obj, g.approach);
  w.add(MotionKind::kGrasp, i, g.hand, obj, g.grasp_motion);
  w.motions.back().fingers = g.grasp.closed_fingers;
  w.motions.back().attach = true;
  w.q = g.closed_state;
  const int tcp = w.m->tool_link(g.hand);
  w.scene.attach(obj, tcp, w.tool(g.hand), w.m->hand_links(g.hand));
  w.holding[g.hand] = obj;
  w.released.erase(g.hand);
  w.taken_at[obj] = stood;
  w.demo_taken_at[obj] = a.position.value;
  for (const auto& d : g.dropped) rep.dropped.push_back(d);
  auto lift = w.move(g.hand, raised(w.tool(g.hand), w.o->lift));
  if (!lift) {
    rep.explanation =
        explain(g, obj) + " But the " + obj + " could not be lifted: " + lift.error().message + ".";
    return std::nullopt;
  }
  w.add(MotionKind::kLift, i, g.hand, obj, std::move(lift.value()));
  rep.explanation = explain(g, obj);
  return g.hand;
}

}  // namespace task_detail

namespace {

using namespace task_detail;

ActionReport report(int i, const api::HandAction& a) {
  ActionReport r;
  r.action = i;
  r.symbol = a.action_symbol.value;
  return r;
}

void grasp(Work& w, int i, const api::HandAction& a, const std::string& obj, ActionReport& rep) {
  rep.done = take(w, i, a, obj, rep).has_value();
}

// Every object an action names must be in the scene before anything moves.
void check_bindings(const api::TaskModel& task, const Scene& scene, const ObjectBinding& binding) {
  for (std::size_t i = 0; i < task.actions.size(); ++i) {
    const auto& a = task.actions[i];
    if (a.object_model.value)
      (void)bound(binding, scene, *a.object_model.value,
                  "action[" + std::to_string(i) + "].object_model");
    if (a.target_object)
      (void)bound(binding, scene, *a.target_object,
                  "action[" + std::to_string(i) + "].target_object");
  }
}

// The guarded move of every sub-skill of the task's behaviour (none
// without one). Throws kBadRequest for a direction that is not a unit
// vector or an action_index that is not an action.
std::vector<api::GuardedMove> guarded_moves_of(const api::TaskModel& task) {
  if (!task.behaviour) return {};
  std::vector<api::GuardedMove> moves;
  const auto& skills = task.behaviour->sub_skills;
  try {
    moves = api::guarded_moves(*task.behaviour);
  } catch (const api::InputError& e) {
    throw PlanningError(ErrorKind::kBadRequest, "task.behaviour." + e.field(), e.value(),
                        "expected a unit vector");
  }
  for (std::size_t k = 0; k < skills.size(); ++k) {
    const auto& ix = skills[k].action_index;
    if (ix && (*ix < 0 || *ix >= static_cast<int>(task.actions.size())))
      throw PlanningError(ErrorKind::kBadRequest,
                          "task.behaviour.sub_skills[" + std::to_string(k) + "].action_index",
                          std::to_string(*ix), "expected an index into task.actions");
  }
  return moves;
}

}  // namespace

TaskPlan plan_task(MotionPlanner& planner, const RobotModel& model, const api::TaskModel& task,
                   const Scene& scene, const ObjectBinding& binding, const Eigen::Isometry3d& table,
                   const Eigen::VectorXd& start, const TaskPlannerOptions& options) {
  if (task.actions.empty())
    throw PlanningError(ErrorKind::kEmptyTask, "task.actions", task.id,
                        "the task model has no actions");
  model.check_state(start, "start");
  check_bindings(task, scene, binding);
  Work w{&planner, &model, &table, &options, scene, start, {}, {}, {}, {}, {}, {}};
  w.moves = guarded_moves_of(task);
  TaskPlan plan;
  for (std::size_t idx = 0; idx < task.actions.size(); ++idx) {
    const int i = static_cast<int>(idx);
    const api::HandAction& a = task.actions[idx];
    ActionReport rep = report(i, a);
    switch (a.action_symbol.value) {
      case api::ActionSymbol::kPowerGrasp:
      case api::ActionSymbol::kPrecisionGrasp:
        if (!a.object_model.value) {
          rep.explanation = "No object to grasp: the action has no object model.";
          break;
        }
        grasp(w, i, a, bound(binding, w.scene, *a.object_model.value, "action.object_model"), rep);
        break;
      case api::ActionSymbol::kRelease:
        release(w, task, binding, i, a, rep);
        break;
      case api::ActionSymbol::kPour:
        pour(w, binding, i, a, rep);
        break;
      case api::ActionSymbol::kHandOver:
        hand_over(w, binding, i, a, rep);
        break;
    }
    plan.actions.push_back(std::move(rep));
  }
  plan.motions = std::move(w.motions);
  plan.final_state = w.q;
  plan.complete = std::all_of(plan.actions.begin(), plan.actions.end(),
                              [](const ActionReport& r) { return r.done; });
  return plan;
}

}  // namespace pbd::planning
