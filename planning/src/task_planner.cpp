#include "pbd/planning/task_planner.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "pbd/planning/collision.hpp"
#include "pbd/planning/error.hpp"
#include "pbd/planning/kinematics.hpp"

namespace pbd::planning {

std::string_view to_string(MotionKind k) noexcept {
  switch (k) {
    case MotionKind::kApproach: return "approach";
    case MotionKind::kGrasp: return "grasp";
    case MotionKind::kLift: return "lift";
    case MotionKind::kTransport: return "transport";
    case MotionKind::kPlace: return "place";
    case MotionKind::kRelease: return "release";
    case MotionKind::kRetreat: return "retreat";
    case MotionKind::kPour: return "pour";
    case MotionKind::kHandOver: return "hand_over";
  }
  return "unknown";
}

namespace {

api::Hand other(api::Hand h) { return h == api::Hand::kLeft ? api::Hand::kRight : api::Hand::kLeft; }
std::string side(api::Hand h) { return std::string(api::to_string(h)); }

// State of the plan as it is built: the scene as the motions leave it.
struct Work {
  MotionPlanner* planner;
  const RobotModel* m;
  const Eigen::Isometry3d* table;
  const TaskPlannerOptions* o;
  Scene scene;
  Eigen::VectorXd q;
  std::map<api::Hand, std::string> holding;
  std::vector<TaskMotion> motions;

  [[nodiscard]] Eigen::Isometry3d tool(api::Hand h) const {
    return forward_kinematics(*m, q)[static_cast<std::size_t>(m->tool_link(h))];
  }
  [[nodiscard]] std::optional<api::Hand> holder(const std::string& object) const {
    for (const auto& [h, o] : holding)
      if (o == object) return h;
    return std::nullopt;
  }
  // Plans the arm of `h` from q to a tool pose; the hand may touch `touch`
  // (an object it just let go of, or one the other hand now holds).
  PlanResult move(api::Hand h, const Eigen::Isometry3d& target, const std::string& touch = "") {
    PlannerOptions po = o->grasp.planner;
    if (!touch.empty() && scene.has_object(touch))
      po.allowed_contacts.push_back({touch, m->hand_links(h)});
    return planner->plan_to_pose(scene, side(h) + "_arm", q, target, po);
  }
  void add(MotionKind k, int action, api::Hand h, const std::string& object, Plan plan) {
    q = plan.goal_state;
    TaskMotion t;
    t.kind = k;
    t.action = action;
    t.hand = h;
    t.object = object;
    t.plan = std::move(plan);
    motions.push_back(std::move(t));
  }
};

Eigen::Isometry3d raised(const Eigen::Isometry3d& t, double dz) {
  Eigen::Isometry3d r = t;
  r.translation().z() += dz;
  return r;
}

const std::string& bound(const ObjectBinding& b, const Scene& scene, const std::string& model_id, const std::string& field) {
  const auto it = b.find(model_id);
  if (it == b.end()) throw PlanningError(ErrorKind::kUnknownObject, field, model_id, "no scene object is bound to this object model");
  if (!scene.has_object(it->second))
    throw PlanningError(ErrorKind::kUnknownObject, field, it->second, "the object bound to model '" + model_id + "' is not in the scene");
  return it->second;
}

// The step of the abstraction an action belongs to, if any.
const api::TaskStep* step_of(const api::TaskModel& task, int action) {
  for (const auto& s : task.steps)
    if (std::find(s.actions.begin(), s.actions.end(), action) != s.actions.end()) return &s;
  return nullptr;
}

ActionReport report(int i, const api::HandAction& a) {
  ActionReport r;
  r.action = i;
  r.symbol = a.action_symbol.value;
  return r;
}

void grasp(Work& w, int i, const api::HandAction& a, const std::string& obj, ActionReport& rep) {
  const auto r = plan_grasp_action(*w.planner, *w.m, w.scene, a, obj, *w.table, w.q, w.o->grasp);
  if (!r) {
    rep.dropped = r.error().dropped;
    rep.explanation = r.error().reason + ".";
    return;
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
  rep.dropped = g.dropped;
  auto lift = w.move(g.hand, raised(w.tool(g.hand), w.o->lift));
  if (!lift) {
    rep.explanation = explain(g, obj) + " But the " + obj + " could not be lifted: " + lift.error().message + ".";
    return;
  }
  w.add(MotionKind::kLift, i, g.hand, obj, std::move(lift.value()));
  rep.done = true;
  rep.explanation = explain(g, obj);
}

void release(Work& w, const api::TaskModel& task, const ObjectBinding& binding, int i, const api::HandAction& a,
             ActionReport& rep) {
  const api::Hand wanted = a.hand.value == api::ActionHand::kLeft ? api::Hand::kLeft : api::Hand::kRight;
  std::string obj;
  if (a.object_model.value) obj = bound(binding, w.scene, *a.object_model.value, "action[" + std::to_string(i) + "].object_model");
  else if (w.holding.count(wanted)) obj = w.holding.at(wanted);
  const auto hand = obj.empty() ? std::nullopt : w.holder(obj);
  if (!hand) {
    rep.explanation = "Nothing to release: " + (obj.empty() ? "the " + side(wanted) + " hand holds nothing" : "the " + obj + " is not held") + ".";
    return;
  }
  if (*hand != wanted && a.hand.value != api::ActionHand::kBoth)
    rep.dropped.push_back({api::AttributeKind::kHand, "the " + side(*hand) + " hand holds the " + obj + " since its grasp"});
  const AttachedObject held = *w.scene.attached_object(obj);  // a copy: w changes below
  // Where the model puts the object: by its relation to the reference when
  // the abstraction has one, else at the demonstrated position.
  Eigen::Vector2d xy = a.position.value.head<2>();
  std::string where = "where it was put down in the demonstration";
  const api::TaskStep* step = step_of(task, i);
  if (step && step->relation.reference) {
    const std::string& ref = bound(binding, w.scene, *step->relation.reference, "step.relation.reference");
    const Eigen::Vector3d ref_table = w.table->inverse() * w.scene.object(ref).pose.translation();
    xy = ref_table.head<2>() + step->relation.offset_m.head<2>();
    where = std::string(api::to_string(step->relation.kind)) + " the " + ref + " as in the task model";
  }
  const Eigen::Isometry3d object_now = w.tool(*hand) * held.object.pose;
  auto tool_for = [&](const Eigen::Vector2d& p) {
    Eigen::Isometry3d placed = object_now;
    placed.translation() = *w.table * Eigen::Vector3d(p.x(), p.y(), held.object.shape.half_extents().z() + w.o->place_clearance);
    return placed * held.object.pose.inverse();
  };
  // Exact first; with Position dropped, free spots around it, nearest first.
  std::vector<Eigen::Vector2d> spots{xy};
  const bool may_drop_position = a.priority(api::AttributeKind::kPosition) < a.priority(api::AttributeKind::kActionSymbol);
  if (may_drop_position)
    for (const double r : {0.06, 0.12})
      for (int k = 0; k < 8; ++k) spots.push_back(xy + r * Eigen::Vector2d(std::cos(k * std::numbers::pi / 4), std::sin(k * std::numbers::pi / 4)));
  std::string why;
  for (std::size_t s = 0; s < spots.size(); ++s) {
    const Eigen::Isometry3d put = tool_for(spots[s]);
    auto transport = w.move(*hand, raised(put, w.o->lift));
    if (!transport) {
      if (s == 0) why = transport.error().message;
      continue;
    }
    Work trial = w;  // place from where the transport ends
    trial.add(MotionKind::kTransport, i, *hand, obj, std::move(transport.value()));
    auto place = trial.move(*hand, put);
    if (!place) {
      if (s == 0) why = place.error().message;
      continue;
    }
    trial.add(MotionKind::kPlace, i, *hand, obj, std::move(place.value()));
    w = std::move(trial);
    if (s > 0) {
      std::string reason = "the " + obj;
      reason += " could not be put " + where;
      reason += " (" + why + "), so it was put ";
      reason += std::to_string(std::lround(100 * (spots[s] - xy).norm())) + " cm from there";
      rep.dropped.push_back({api::AttributeKind::kPosition, std::move(reason)});
    }
    // Open the hand and let go.
    TaskMotion open;
    open.kind = MotionKind::kRelease;
    open.action = i;
    open.hand = *hand;
    open.object = obj;
    open.fingers = open_fingers(*w.m, *hand);
    open.detach = true;
    apply_fingers(open.fingers, w.q);
    w.motions.push_back(std::move(open));
    w.scene.detach(obj, w.tool(*hand));
    w.holding.erase(*hand);
    auto retreat = w.move(*hand, raised(w.tool(*hand), w.o->retreat), obj);
    if (retreat) w.add(MotionKind::kRetreat, i, *hand, obj, std::move(retreat.value()));
    rep.done = true;
    rep.explanation = "Put the " + obj + " down with the " + side(*hand) + " hand, " + (s == 0 ? where : "near " + where) + ".";
    for (const auto& d : rep.dropped) rep.explanation += " Dropped " + std::string(api::to_string(d.attribute)) + ": " + d.reason + ".";
    if (!retreat) rep.explanation += " The hand could not back off: " + retreat.error().message + ".";
    return;
  }
  rep.explanation = "Gave up putting the " + obj + " down " + where + ": " + why + ".";
}

void pour(Work& w, const ObjectBinding& binding, int i, const api::HandAction& a, ActionReport& rep) {
  const api::Hand wanted = a.hand.value == api::ActionHand::kLeft ? api::Hand::kLeft : api::Hand::kRight;
  std::string src;
  if (a.object_model.value) src = bound(binding, w.scene, *a.object_model.value, "action[" + std::to_string(i) + "].object_model");
  else if (w.holding.count(wanted)) src = w.holding.at(wanted);
  const auto hand = src.empty() ? std::nullopt : w.holder(src);
  if (!hand || !a.target_object) {
    rep.explanation = !hand ? "Nothing to pour from: no container is held." : "Nothing to pour into: the action has no target object.";
    return;
  }
  const std::string& tgt = bound(binding, w.scene, *a.target_object, "action[" + std::to_string(i) + "].target_object");
  const AttachedObject held = *w.scene.attached_object(src);  // copies: w changes below
  const SceneObject into = w.scene.object(tgt);
  // Container upright over the target, its bottom clear of the target's top.
  Eigen::Isometry3d over = w.tool(*hand) * held.object.pose;
  over.translation() = into.pose.translation() +
                       Eigen::Vector3d(0, 0, into.shape.half_extents().z() + held.object.shape.half_extents().z() + 0.06);
  const Eigen::Isometry3d tool_over = over * held.object.pose.inverse();
  auto transport = w.move(*hand, tool_over);
  if (!transport) {
    rep.explanation = "Could not bring the " + src + " over the " + tgt + ": " + transport.error().message + ".";
    return;
  }
  Work trial = w;
  trial.add(MotionKind::kTransport, i, *hand, src, std::move(transport.value()));
  // Tilt the container about a horizontal axis through its centre, towards
  // either side, whichever the arm can do.
  for (const double sign : {1.0, -1.0}) {
    Eigen::Isometry3d tilted = Eigen::Translation3d(over.translation()) *
                               Eigen::AngleAxisd(sign * w.o->pour_tilt, Eigen::Vector3d::UnitX()) *
                               Eigen::Translation3d(-over.translation()) * tool_over;
    auto tilt = trial.move(*hand, tilted);
    if (!tilt) continue;
    Work poured = trial;
    poured.add(MotionKind::kPour, i, *hand, src, std::move(tilt.value()));
    auto back = poured.move(*hand, tool_over);
    if (!back) continue;
    poured.add(MotionKind::kPour, i, *hand, src, std::move(back.value()));
    w = std::move(poured);
    rep.done = true;
    rep.explanation = "Poured from the " + src;
    rep.explanation += " into the " + tgt;
    rep.explanation += " with the " + side(*hand) + " hand.";
    return;
  }
  rep.explanation = "Could not tilt the " + src + " over the " + tgt + ".";
}

void hand_over(Work& w, const ObjectBinding& binding, int i, const api::HandAction& a, ActionReport& rep) {
  std::string obj;
  if (a.object_model.value) obj = bound(binding, w.scene, *a.object_model.value, "action[" + std::to_string(i) + "].object_model");
  else if (a.hand.value != api::ActionHand::kBoth) {
    const api::Hand h = a.hand.value == api::ActionHand::kLeft ? api::Hand::kLeft : api::Hand::kRight;
    if (w.holding.count(h)) obj = w.holding.at(h);
  }
  const auto giver = obj.empty() ? std::nullopt : w.holder(obj);
  if (!giver) {
    rep.explanation = "Nothing to hand over: the object is not held.";
    return;
  }
  const api::Hand receiver = other(*giver);
  // The hands meet over the table, palms facing, the object between them.
  const double gap = std::max(0.08, w.scene.attached_object(obj)->object.shape.bounding_radius() + 0.05);
  const Eigen::Matrix3d to_left = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, 1, 0, -1, 0).finished();
  const Eigen::Matrix3d to_right = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, -1, 0, 1, 0).finished();
  const Group& both = w.m->group("both_arms");
  CollisionChecker check(*w.m, w.scene);
  check.allow_contact(obj, w.m->hand_links(receiver));
  std::string why = "no place above the table where both hands meet";
  // Meeting points: above the table, towards the robot (root frame offsets
  // from the table's centre).
  for (const Eigen::Vector3d& offset : {Eigen::Vector3d(-0.13, 0, 0.30), Eigen::Vector3d(-0.18, 0, 0.40), Eigen::Vector3d(-0.08, 0, 0.25)}) {
    const Eigen::Vector3d at = w.table->translation() + offset;
    Eigen::Isometry3d right = Eigen::Isometry3d::Identity(), left = Eigen::Isometry3d::Identity();
    right.linear() = to_left;
    right.translation() = at - Eigen::Vector3d(0, gap, 0);
    left.linear() = to_right;
    left.translation() = at + Eigen::Vector3d(0, gap, 0);
    IkOptions ik;
    ik.accept = [&](const Eigen::VectorXd& s) { return !check.in_collision(s); };
    ik.deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(500);
    const auto qr = solve_ik(*w.m, w.m->arm(api::Hand::kRight), right, w.q, ik);
    if (!qr) continue;
    const auto ql = solve_ik(*w.m, w.m->arm(api::Hand::kLeft), left, qr.value(), ik);
    if (!ql) continue;
    Eigen::VectorXd goal(static_cast<Eigen::Index>(both.variables.size()));
    for (std::size_t k = 0; k < both.variables.size(); ++k) goal[static_cast<Eigen::Index>(k)] = ql.value()[both.variables[k]];
    PlannerOptions po = w.o->grasp.planner;
    po.allowed_contacts.push_back({obj, w.m->hand_links(receiver)});
    auto meet = w.planner->plan(w.scene, "both_arms", w.q, goal, po);
    if (!meet) {
      why = meet.error().message;
      continue;
    }
    w.add(MotionKind::kHandOver, i, *giver, obj, std::move(meet.value()));
    TaskMotion& t = w.motions.back();
    t.receiver = receiver;
    t.detach = true;
    t.fingers = open_fingers(*w.m, *giver);
    apply_fingers(t.fingers, w.q);
    w.scene.detach(obj, w.tool(*giver));
    w.scene.attach(obj, w.m->tool_link(receiver), w.tool(receiver), w.m->hand_links(receiver));
    w.holding.erase(*giver);
    w.holding[receiver] = obj;
    // The giver backs off along its palm's normal.
    const Eigen::Isometry3d g = w.tool(*giver);
    auto away = w.move(*giver, Eigen::Translation3d(-w.o->retreat * g.linear().col(2)) * g, obj);
    if (away) w.add(MotionKind::kRetreat, i, *giver, obj, std::move(away.value()));
    rep.done = true;
    rep.explanation = "Handed the " + obj + " from the " + side(*giver) + " hand to the " + side(receiver) + " hand.";
    return;
  }
  rep.explanation = "Could not hand the " + obj + " over: " + why + ".";
}

}  // namespace

TaskPlan plan_task(MotionPlanner& planner, const RobotModel& model, const api::TaskModel& task, const Scene& scene,
                   const ObjectBinding& binding, const Eigen::Isometry3d& table, const Eigen::VectorXd& start,
                   const TaskPlannerOptions& options) {
  if (task.actions.empty()) throw PlanningError(ErrorKind::kEmptyTask, "task.actions", task.id, "the task model has no actions");
  model.check_state(start, "start");
  // Every object an action names must be in the scene before anything moves.
  for (std::size_t i = 0; i < task.actions.size(); ++i) {
    const auto& a = task.actions[i];
    if (a.object_model.value) (void)bound(binding, scene, *a.object_model.value, "action[" + std::to_string(i) + "].object_model");
    if (a.target_object) (void)bound(binding, scene, *a.target_object, "action[" + std::to_string(i) + "].target_object");
  }
  Work w{&planner, &model, &table, &options, scene, start, {}, {}};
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
      case api::ActionSymbol::kRelease: release(w, task, binding, i, a, rep); break;
      case api::ActionSymbol::kPour: pour(w, binding, i, a, rep); break;
      case api::ActionSymbol::kHandOver: hand_over(w, binding, i, a, rep); break;
    }
    plan.actions.push_back(std::move(rep));
  }
  plan.motions = std::move(w.motions);
  plan.final_state = w.q;
  plan.complete = std::all_of(plan.actions.begin(), plan.actions.end(), [](const ActionReport& r) { return r.done; });
  return plan;
}

ExecutionResult execute(const RobotModel& model, const api::TaskModel& task, const Scene& scene, const ObjectBinding& binding,
                        const Eigen::Isometry3d& table, const Eigen::VectorXd& start, const TaskPlan& plan, double tolerance) {
  ExecutionResult out;
  out.scene = scene;
  Eigen::VectorXd q = start;
  auto tool = [&](api::Hand h) { return forward_kinematics(model, q)[static_cast<std::size_t>(model.tool_link(h))]; };
  for (const TaskMotion& m : plan.motions) {
    if (m.plan) {
      // Every point of the trajectory, in order; held objects are attached
      // to their link and so move with it.
      const Group& g = model.group(m.plan->group);
      for (const auto& p : m.plan->trajectory.points)
        for (std::size_t k = 0; k < g.variables.size(); ++k) q[g.variables[k]] = p.positions[k];
    }
    apply_fingers(m.fingers, q);
    if (m.attach) out.scene.attach(m.object, model.tool_link(m.hand), tool(m.hand), model.hand_links(m.hand));
    if (m.detach) {
      out.scene.detach(m.object, tool(m.hand));
      if (m.receiver) out.scene.attach(m.object, model.tool_link(*m.receiver), tool(*m.receiver), model.hand_links(*m.receiver));
    }
  }
  out.final_state = q;
  out.goal_reached = true;
  for (std::size_t s = 0; s < task.steps.size(); ++s) {
    const api::TaskStep& step = task.steps[s];
    if (!step.relation.reference || step.object.empty()) continue;
    GoalCheck c;
    c.step = static_cast<int>(s);
    c.object = bound(binding, out.scene, step.object, "step.object");
    c.reference = bound(binding, out.scene, *step.relation.reference, "step.relation.reference");
    c.expected = step.relation.offset_m;
    if (!out.scene.attached_object(c.object) && !out.scene.attached_object(c.reference)) {
      c.actual = table.linear().transpose() * (out.scene.object(c.object).pose.translation() - out.scene.object(c.reference).pose.translation());
      c.error = (c.actual - c.expected).head<2>().norm();
      c.ok = c.error <= tolerance;
    } else {
      c.error = INFINITY;  // still in a hand
    }
    out.goal_reached = out.goal_reached && c.ok;
    out.goals.push_back(c);
  }
  return out;
}

}  // namespace pbd::planning
