#include "pbd/planning/tasks/task_planner.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <numbers>

#include "pbd/planning/collision/collision.hpp"
#include "pbd/planning/error/error.hpp"
#include "pbd/planning/robot/kinematics.hpp"
#include "words.hpp"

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

namespace {

using detail::cm;
using detail::other;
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
  // Where each object stood (table frame) when it was taken, and where the
  // demonstration took it (the grasp action's position), so that a release
  // may move it from where it was taken by the demonstration's offset.
  std::map<std::string, Eigen::Vector3d> taken_at, demo_taken_at;
  // The object each hand let go of last: the open hand may still touch it
  // (when its retreat could not be planned, it stays there).
  std::map<api::Hand, std::string> released;
  // The guarded move of every sub-skill of the task's behaviour (index =
  // sub-skill).
  std::vector<api::GuardedMove> moves;

  [[nodiscard]] PlannerOptions planner_options() const {
    PlannerOptions po = o->grasp.planner;
    for (const auto& [h, obj] : released)
      if (scene.has_object(obj)) po.allowed_contacts.push_back({obj, m->hand_links(h)});
    return po;
  }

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
    PlannerOptions po = planner_options();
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

// Grasps and lifts `obj` for action i (a grasp, or a pour or hand-over of
// an object not yet held), with the grasp fallbacks; hands that hold
// something are not used. Adds the dropped attributes to rep; returns the
// hand on success.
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

void grasp(Work& w, int i, const api::HandAction& a, const std::string& obj, ActionReport& rep) {
  rep.done = take(w, i, a, obj, rep).has_value();
}

// The pose of a scene object now, free or held (root frame).
Eigen::Isometry3d pose_now(const Work& w, const std::string& name) {
  if (const AttachedObject* held = w.scene.attached_object(name))
    return forward_kinematics(*w.m, w.q)[static_cast<std::size_t>(held->link)] * held->object.pose;
  return w.scene.object(name).pose;
}
const Shape& shape_of(const Work& w, const std::string& name) {
  if (const AttachedObject* held = w.scene.attached_object(name)) return held->object.shape;
  return w.scene.object(name).shape;
}

// "make_contact_translation along -z": the kind and the direction's axis.
std::string words(const api::SubSkill& s) {
  std::string d;
  for (int k = 0; k < 3; ++k)
    if (std::abs(s.direction[k]) > 0.5) d = std::string(s.direction[k] < 0 ? "-" : "+") + "xyz"[k];
  return std::string(api::to_string(s.kind)) + (d.empty() ? "" : " along " + d);
}

// `s` as a sentence: capitalised, with a full stop.
std::string sentence(std::string s) {
  if (!s.empty()) s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
  return s + ".";
}

// "slide_translation along -z, make_contact_translation along -z".
std::string chain_words(const api::TaskModel& task, const std::vector<int>& chain) {
  std::string names;
  for (const int k : chain)
    names += (names.empty() ? "" : ", ") +
             words(task.behaviour->sub_skills[static_cast<std::size_t>(k)]);
  return names;
}

// A checker of `scene` that, like the planner, lets the hands touch what
// they let go of last (planner_options()).
CollisionChecker checker(const Work& w, const Scene& scene) {
  CollisionChecker check(*w.m, scene);
  for (const auto& c : w.planner_options().allowed_contacts)
    if (scene.has_object(c.object)) check.allow_contact(c.object, c.links);
  return check;
}

// The first pair `check` finds in collision at the full state q, described;
// nullopt when none.
std::optional<std::string> collision_at(CollisionChecker& check, const Eigen::VectorXd& q) {
  if (!check.in_collision(q)) return std::nullopt;
  const auto c = check.contacts(q, 1);
  return c.empty() ? std::string("a collision") : to_string(c.front());
}

// The first point of `t` (a trajectory of group `g` from the full state q)
// in collision, described; nullopt when none.
std::optional<std::string> first_collision(CollisionChecker& check, const Group& g,
                                           Eigen::VectorXd q, const JointTrajectory& t) {
  for (Eigen::Index c = 0; c < t.positions.cols(); ++c) {
    for (std::size_t k = 0; k < g.variables.size(); ++k)
      q[g.variables[k]] = t.positions(static_cast<Eigen::Index>(k), c);
    if (auto hit = collision_at(check, q)) return hit;
  }
  return std::nullopt;
}

// Puts the held `obj` down at `xy` (table frame) by the sub-skills `chain`
// (indices into the task's sub-skills) that refine release i: a transport
// to where they start, then one guarded move each. Commits the motions to w;
// returns why not, or nullopt when done.
std::optional<std::string> guarded_place(Work& w, const api::TaskModel& task, int i, api::Hand hand,
                                         const std::string& obj, const Eigen::Vector2d& xy,
                                         const std::vector<int>& chain) {
  const auto& skills = task.behaviour->sub_skills;
  const AttachedObject held = *w.scene.attached_object(obj);  // a copy: w changes below
  const Eigen::Isometry3d& table = *w.table;
  // Where the chain ends: at xy, turned as held, the bottom on the contact
  // the last downward translation reached (else on the table).
  double bottom = w.o->place_clearance;
  for (const int k : chain) {
    const api::SubSkill& s = skills[static_cast<std::size_t>(k)];
    if (!w.moves[static_cast<std::size_t>(k)].rotation && s.direction.z() < -0.5)
      bottom = s.axis_point.z();
  }
  Eigen::Isometry3d object = w.tool(hand) * held.object.pose;
  object.translation() =
      table * Eigen::Vector3d(xy.x(), xy.y(), bottom + held.object.shape.half_extents().z());
  // Rotation axes move with the place, from the demonstrated one.
  const Eigen::Vector2d demo_xy =
      task.actions[static_cast<std::size_t>(i)].position.value.head<2>();
  const Eigen::Vector3d shift((xy - demo_xy).x(), (xy - demo_xy).y(), 0);
  std::vector<GuardedMotion> motions;
  for (const int k : chain) {
    const api::SubSkill& s = skills[static_cast<std::size_t>(k)];
    GuardedMotion g;
    g.sub_skill = k;
    g.kind = s.kind;
    g.move = w.moves[static_cast<std::size_t>(k)];
    g.move.axis_point += shift;
    g.travel = s.distance > 0 ? s.distance : g.move.max_travel;
    motions.push_back(g);
  }
  // Back from the end, by the inverse of each move, to where the chain starts.
  for (auto g = motions.rbegin(); g != motions.rend(); ++g) {
    const Eigen::Vector3d dir = table.linear() * g->move.direction;
    if (g->move.rotation) {
      const Eigen::Vector3d point = table * g->move.axis_point;
      object = Eigen::Translation3d(point) * Eigen::AngleAxisd(-g->travel, dir) *
               Eigen::Translation3d(-point) * object;
    } else {
      object.translation() -= g->travel * dir;
    }
  }
  auto transport = w.move(hand, object * held.object.pose.inverse());
  if (!transport)
    return "the " + side(hand) + " hand could not bring the " + obj +
           " to where its sub-skills start (" + transport.error().message + ")";
  Work trial = w;
  trial.add(MotionKind::kTransport, i, hand, obj, std::move(transport.value()));
  // The robot may not touch anything along the chain but the object it
  // holds, which is meant to touch its environment: checked without it.
  Scene without = trial.scene;
  without.detach(obj, trial.tool(hand));
  without.remove_object(obj);
  CollisionChecker check = checker(trial, without);
  const std::string group = side(hand) + "_arm";
  const Group& arm = w.m->group(group);
  GuardedMoveOptions go = w.o->guarded;
  go.table = table;
  for (const GuardedMotion& g : motions) {
    const std::string what = "sub-skill " + std::to_string(g.sub_skill) + " (" +
                             words(skills[static_cast<std::size_t>(g.sub_skill)]) + ")";
    api::GuardedMove planned = g.move;
    planned.max_travel = g.travel;
    const auto t0 = std::chrono::steady_clock::now();
    auto seg = plan_guarded_move(*w.m, group, trial.q, planned, go);
    if (!seg) return what + " could not be planned: " + seg.error().message;
    if (const auto hit = first_collision(check, arm, trial.q, seg.value().trajectory))
      return what + " would bring the robot into collision (" + *hit + ")";
    Plan plan;
    plan.group = group;
    plan.trajectory = std::move(seg.value().trajectory);
    plan.goal_state = seg.value().end_state;
    plan.planner = "guarded_move";
    plan.planning_time =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    trial.add(MotionKind::kGuardedMove, i, hand, obj, std::move(plan));
    trial.motions.back().guarded = g;
  }
  // The hand opens where the chain ends: free of everything but the object.
  Scene placed = trial.scene;
  placed.detach(obj, trial.tool(hand));
  CollisionChecker open_check = checker(trial, placed);
  open_check.allow_contact(obj, w.m->hand_links(hand));
  Eigen::VectorXd opened = trial.q;
  apply_fingers(open_fingers(*w.m, hand), opened);
  if (const auto hit = collision_at(open_check, opened))
    return "the " + side(hand) + " hand could not open where the sub-skills end (" + *hit + ")";
  w = std::move(trial);
  return std::nullopt;
}

void release(Work& w, const api::TaskModel& task, const ObjectBinding& binding, int i,
             const api::HandAction& a, ActionReport& rep) {
  const api::Hand wanted =
      a.hand.value == api::ActionHand::kLeft ? api::Hand::kLeft : api::Hand::kRight;
  std::string obj;
  if (a.object_model.value)
    obj = bound(binding, w.scene, *a.object_model.value,
                "action[" + std::to_string(i) + "].object_model");
  else if (w.holding.count(wanted))
    obj = w.holding.at(wanted);
  const auto hand = obj.empty() ? std::nullopt : w.holder(obj);
  if (!hand) {
    rep.explanation = "Nothing to release: " +
                      (obj.empty() ? "the " + side(wanted) + " hand holds nothing"
                                   : "the " + obj + " is not held") +
                      ".";
    return;
  }
  if (*hand != wanted && a.hand.value != api::ActionHand::kBoth)
    rep.dropped.push_back({api::AttributeKind::kHand,
                           "the " + side(*hand) + " hand holds the " + obj + " since its grasp"});
  const AttachedObject held = *w.scene.attached_object(obj);  // a copy: w changes below
  // Where the model puts the object: by its relation to the reference when
  // the abstraction has one, else at the demonstrated position.
  Eigen::Vector2d xy = a.position.value.head<2>();
  std::string where = "where it was put down in the demonstration";
  const api::TaskStep* step = step_of(task, i);
  if (step && step->relation.reference) {
    const std::string& ref =
        bound(binding, w.scene, *step->relation.reference, "step.relation.reference");
    const Eigen::Vector3d ref_table = w.table->inverse() * w.scene.object(ref).pose.translation();
    xy = ref_table.head<2>() + step->relation.offset_m.head<2>();
    where =
        std::string(api::to_string(step->relation.kind)) + " the " + ref + " as in the task model";
  }
  const Eigen::Isometry3d object_now = w.tool(*hand) * held.object.pose;
  auto tool_for = [&](const Eigen::Vector2d& p) {
    Eigen::Isometry3d placed = object_now;
    placed.translation() =
        *w.table *
        Eigen::Vector3d(p.x(), p.y(), held.object.shape.half_extents().z() + w.o->place_clearance);
    return placed * held.object.pose.inverse();
  };
  // Exact first; with Position dropped, free spots around it, nearest first.
  std::vector<Eigen::Vector2d> spots{xy};
  std::vector<std::string> spot_words{where};
  const PlaceFallbackOptions& fallback = w.o->place_fallback;
  const bool may_drop_position =
      a.priority(api::AttributeKind::kPosition) < a.priority(api::AttributeKind::kActionSymbol);
  auto ring = [&](const Eigen::Vector2d& c, double r, const std::string& words) {
    for (int k = 0; k < fallback.ring_spots; ++k) {
      spots.push_back(
          c + r * Eigen::Vector2d(std::cos(2 * k * std::numbers::pi / fallback.ring_spots),
                                  std::sin(2 * k * std::numbers::pi / fallback.ring_spots)));
      spot_words.push_back(words);
    }
  };
  if (may_drop_position) {
    // Without a reference, in a rearranged scene: as far from where it was
    // taken here as the demonstration put it from where it was taken there.
    if (!(step && step->relation.reference) && w.taken_at.count(obj) &&
        w.demo_taken_at.count(obj)) {
      const Eigen::Vector2d offset = (a.position.value - w.demo_taken_at.at(obj)).head<2>();
      const Eigen::Vector2d moved = w.taken_at.at(obj).head<2>() + offset;
      if ((moved - xy).norm() > fallback.moved_apart) {
        const std::string words =
            offset.norm() < fallback.put_back
                ? "back where it was taken here, as the demonstration put it back where it took it"
                : "where it was taken here, moved " + cm(offset.norm()) +
                      " as in the demonstration";
        spots.push_back(moved);
        spot_words.push_back(words);
        ring(moved, fallback.taken_ring, "near where it was taken");
      }
    }
    for (const double r : fallback.rings) ring(xy, r, "near " + where);
  }
  // The sub-skills that refine this release, in order.
  std::vector<int> chain;
  if (task.behaviour)
    for (std::size_t k = 0; k < task.behaviour->sub_skills.size(); ++k)
      if (task.behaviour->sub_skills[k].action_index == i) chain.push_back(static_cast<int>(k));
  std::string why;
  for (std::size_t s = 0; s < spots.size(); ++s) {
    const Eigen::Isometry3d put = tool_for(spots[s]);
    bool guarded = false;
    if (s == 0 && !chain.empty()) {
      const auto not_guarded = guarded_place(w, task, i, *hand, obj, spots[s], chain);
      guarded = !not_guarded;
      if (not_guarded) {
        rep.behaviour_fallback = "the " + obj + "'s sub-skills (" + chain_words(task, chain) +
                                 ") could not be planned as guarded moves: " + *not_guarded;
      }
    }
    // Without sub-skills: above the place, then down onto the table.
    const auto plain = [&] {
      auto transport = w.move(*hand, raised(put, w.o->lift));
      if (!transport) {
        if (s == 0) why = transport.error().message;
        return false;
      }
      Work trial = w;  // place from where the transport ends
      trial.add(MotionKind::kTransport, i, *hand, obj, std::move(transport.value()));
      auto place = trial.move(*hand, put);
      if (!place) {
        if (s == 0) why = place.error().message;
        return false;
      }
      trial.add(MotionKind::kPlace, i, *hand, obj, std::move(place.value()));
      w = std::move(trial);
      return true;
    };
    if (!guarded && !plain()) continue;
    if (s > 0) {
      std::string reason = "the " + obj;
      reason += " could not be put " + where;
      reason += " (" + why + "), so it was put " + spot_words[s] + ", ";
      reason += cm((spots[s] - xy).norm()) + " from the place it could not reach";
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
    w.released[*hand] = obj;
    auto retreat = w.move(*hand, raised(w.tool(*hand), w.o->retreat), obj);
    if (retreat) w.add(MotionKind::kRetreat, i, *hand, obj, std::move(retreat.value()));
    rep.done = true;
    rep.explanation =
        "Put the " + obj + " down with the " + side(*hand) + " hand, " + spot_words[s];
    if (guarded) {
      rep.explanation += ", by " +
                         std::string(chain.size() == 1 ? "its sub-skill" : "its sub-skills") +
                         " as guarded moves (" + chain_words(task, chain) + ")";
    }
    rep.explanation += ".";
    for (const auto& d : rep.dropped)
      rep.explanation +=
          " Dropped " + std::string(api::to_string(d.attribute)) + ": " + d.reason + ".";
    if (rep.behaviour_fallback) rep.explanation += " " + sentence(*rep.behaviour_fallback);
    if (!retreat)
      rep.explanation += " The hand could not back off: " + retreat.error().message + ".";
    return;
  }
  rep.explanation = "Gave up putting the " + obj + " down " + where + ": " + why + ".";
  if (rep.behaviour_fallback) rep.explanation += " " + sentence(*rep.behaviour_fallback);
}

// Brings the held `src` over `tgt` (free or in the other hand) and tilts
// it; commits the motions to w. Returns why not, or nullopt when done.
std::optional<std::string> pour_over(Work& w, int i, api::Hand hand, const std::string& src,
                                     const std::string& tgt);

std::optional<std::string> pour_held(Work& w, int i, api::Hand hand, const std::string& src,
                                     const std::string& tgt) {
  auto why = pour_over(w, i, hand, src, tgt);
  const auto holder = w.holder(tgt);
  if (!why || !holder) return why;
  // The other hand holds the target: it brings it over the table's middle,
  // towards the robot, where both arms reach, and the pour is tried there.
  const Eigen::Isometry3d now = w.tool(*holder);
  const Eigen::Vector3d held_at = pose_now(w, tgt).translation();
  for (const Eigen::Vector3d& offset : w.o->pour.meeting_points) {
    const Eigen::Vector3d at = w.table->translation() + offset;
    // The target moves to the meeting point (its centre there), turned
    // about its vertical axis as the holding arm can; the hand keeps its hold.
    for (const double yaw : w.o->pour.target_yaws) {
      const Eigen::Isometry3d meet = Eigen::Translation3d(at) *
                                     Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                     Eigen::Translation3d(-held_at) * now;
      auto bring = w.move(*holder, meet);
      if (!bring) continue;
      Work trial = w;
      trial.add(MotionKind::kTransport, i, *holder, tgt, std::move(bring.value()));
      if (!pour_over(trial, i, hand, src, tgt)) {
        w = std::move(trial);
        return std::nullopt;
      }
      break;  // reached, but no pour from here: the next meeting point
    }
  }
  return *why + ", nor with the " + side(*holder) + " hand bringing the " + tgt +
         " to the middle of the table";
}

std::optional<std::string> pour_over(Work& w, int i, api::Hand hand, const std::string& src,
                                     const std::string& tgt) {
  const AttachedObject held = *w.scene.attached_object(src);  // copies: w changes below
  const Eigen::Isometry3d into = pose_now(w, tgt);
  const double into_top = shape_of(w, tgt).half_extents().z();
  // Container upright over the target, its bottom clear of the target's top.
  Eigen::Isometry3d over = w.tool(hand) * held.object.pose;
  over.translation() =
      into.translation() +
      Eigen::Vector3d(0, 0, into_top + held.object.shape.half_extents().z() + w.o->pour.clearance);
  std::string why = "the " + side(hand) + " hand could not bring the " + src + " over the " + tgt;
  std::string first_error;
  // The hand may come round the container's vertical axis (turning a round
  // container about it changes nothing but the arm's posture).
  for (const double yaw : w.o->pour.container_yaws) {
    const Eigen::Isometry3d turned = Eigen::Translation3d(over.translation()) *
                                     Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                     Eigen::Translation3d(-over.translation()) * over;
    const Eigen::Isometry3d tool_over = turned * held.object.pose.inverse();
    auto transport = w.move(hand, tool_over);
    if (!transport) {
      if (first_error.empty()) first_error = transport.error().message;
      continue;
    }
    why = "the " + side(hand) + " hand could not tilt the " + src + " over the " + tgt;
    Work trial = w;
    trial.add(MotionKind::kTransport, i, hand, src, std::move(transport.value()));
    // Tilt the container about a horizontal axis through its centre, towards
    // any side, whichever the arm can do.
    for (const Eigen::Vector3d& axis :
         std::array<Eigen::Vector3d, 4>{Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(-1, 0, 0),
                                        Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, -1, 0)}) {
      Eigen::Isometry3d tilted = Eigen::Translation3d(turned.translation()) *
                                 Eigen::AngleAxisd(w.o->pour_tilt, axis) *
                                 Eigen::Translation3d(-turned.translation()) * tool_over;
      auto tilt = trial.move(hand, tilted);
      if (!tilt) continue;
      Work poured = trial;
      poured.add(MotionKind::kPour, i, hand, src, std::move(tilt.value()));
      auto back = poured.move(hand, tool_over);
      if (!back) continue;
      poured.add(MotionKind::kPour, i, hand, src, std::move(back.value()));
      w = std::move(poured);
      return std::nullopt;
    }
  }
  return first_error.empty() ? why : why + " (" + first_error + ")";
}

void pour(Work& w, const ObjectBinding& binding, int i, const api::HandAction& a,
          ActionReport& rep) {
  const api::Hand wanted =
      a.hand.value == api::ActionHand::kLeft ? api::Hand::kLeft : api::Hand::kRight;
  std::string src;
  if (a.object_model.value)
    src = bound(binding, w.scene, *a.object_model.value,
                "action[" + std::to_string(i) + "].object_model");
  else if (w.holding.count(wanted))
    src = w.holding.at(wanted);
  if (src.empty()) {
    rep.explanation = "Nothing to pour from: no container is held.";
    return;
  }
  if (!a.target_object) {
    rep.explanation = "Nothing to pour into: the action has no target object.";
    return;
  }
  const std::string& tgt =
      bound(binding, w.scene, *a.target_object, "action[" + std::to_string(i) + "].target_object");
  const auto done = [&](api::Hand h, const std::string& before) {
    rep.done = true;
    rep.explanation = before + (before.empty() ? "" : " ") + "Poured from the " + src +
                      " into the " + tgt + " with the " + side(h) + " hand.";
    if (a.hand.value != api::action_hand(h) && a.hand.value != api::ActionHand::kBoth &&
        std::none_of(rep.dropped.begin(), rep.dropped.end(), [](const DroppedAttribute& d) {
          return d.attribute == api::AttributeKind::kHand;
        }))
      rep.dropped.push_back({api::AttributeKind::kHand,
                             "the " + side(h) + " hand holds the " + src + " since its grasp"});
  };
  if (const auto hand = w.holder(src)) {
    const auto why = pour_held(w, i, *hand, src, tgt);
    if (!why) return done(*hand, "");
    rep.explanation = "Could not pour: " + *why + ".";
    return;
  }
  // The gesture took the container too: grasp it first, with the grasp's
  // fallbacks (Position, then Hand: the other arm).
  const Work before = w;
  const ActionReport first = rep;
  const auto hand = take(w, i, a, src, rep);
  if (!hand) {
    rep.explanation = "Could not take the " + src + " to pour from it: " + rep.explanation;
    return;
  }
  auto why = pour_held(w, i, *hand, src, tgt);
  if (!why) return done(*hand, rep.explanation);
  // The hand that took it cannot pour: with Hand dropped, the other arm
  // takes it and pours, if it is free and has not failed already.
  const api::Hand o = other(*hand);
  const bool hand_dropped = std::any_of(
      rep.dropped.begin(), rep.dropped.end(),
      [](const DroppedAttribute& d) { return d.attribute == api::AttributeKind::kHand; });
  if (!hand_dropped && !before.holding.count(o) &&
      a.priority(api::AttributeKind::kHand) < a.priority(api::AttributeKind::kActionSymbol)) {
    Work retry = before;
    ActionReport r2 = first;
    r2.dropped.push_back({api::AttributeKind::kHand, *why});
    api::HandAction forced = a;
    forced.hand.value = api::action_hand(o);
    forced.set_priority(api::AttributeKind::kHand, api::kMaxPriority);  // this time the hand stays
    if (const auto h2 = take(retry, i, forced, src, r2)) {
      const auto why2 = pour_held(retry, i, *h2, src, tgt);
      if (!why2) {
        w = std::move(retry);
        rep = std::move(r2);
        return done(*h2, rep.explanation);
      }
      why = *why + "; " + *why2;
    } else {
      why = *why + "; " + r2.explanation;
    }
  }
  w = before;  // nothing of this action happens
  const auto kept = rep.dropped;
  rep = first;
  rep.dropped = kept;
  rep.explanation = "Could not pour from the " + src + " into the " + tgt + ": " + *why + ".";
}

void hand_over(Work& w, const ObjectBinding& binding, int i, const api::HandAction& a,
               ActionReport& rep) {
  std::string obj;
  if (a.object_model.value)
    obj = bound(binding, w.scene, *a.object_model.value,
                "action[" + std::to_string(i) + "].object_model");
  else if (a.hand.value != api::ActionHand::kBoth) {
    const api::Hand h =
        a.hand.value == api::ActionHand::kLeft ? api::Hand::kLeft : api::Hand::kRight;
    if (w.holding.count(h)) obj = w.holding.at(h);
  }
  auto giver = obj.empty() ? std::nullopt : w.holder(obj);
  if (!giver && !obj.empty()) {
    // Not held yet: the giver takes it first, with the grasp's fallbacks
    // (Position, then Hand: the other arm).
    giver = take(w, i, a, obj, rep);
    if (!giver) {
      rep.explanation = "Could not take the " + obj + " to hand it over: " + rep.explanation;
      return;
    }
  }
  if (!giver) {
    rep.explanation = "Nothing to hand over: the object is not held.";
    return;
  }
  const api::Hand receiver = other(*giver);
  // The hands meet over the table, palms facing, the object between them.
  const HandOverOptions& ho = w.o->hand_over;
  const double gap = std::max(
      ho.min_gap, w.scene.attached_object(obj)->object.shape.bounding_radius() + ho.gap_margin);
  const Eigen::Matrix3d to_left = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, 1, 0, -1, 0).finished();
  const Eigen::Matrix3d to_right = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, -1, 0, 1, 0).finished();
  const Group& both = w.m->group("both_arms");
  CollisionChecker check(*w.m, w.scene);
  check.allow_contact(obj, w.m->hand_links(receiver));
  for (const auto& c : w.planner_options().allowed_contacts) check.allow_contact(c.object, c.links);
  std::string why = "no place above the table where both hands meet";
  // Meeting points: above the table, towards the robot (root frame offsets
  // from the table frame's origin).
  for (const Eigen::Vector3d& offset : ho.meeting_points) {
    const Eigen::Vector3d at = w.table->translation() + offset;
    Eigen::Isometry3d right = Eigen::Isometry3d::Identity(), left = Eigen::Isometry3d::Identity();
    right.linear() = to_left;
    right.translation() = at - Eigen::Vector3d(0, gap, 0);
    left.linear() = to_right;
    left.translation() = at + Eigen::Vector3d(0, gap, 0);
    IkOptions ik;
    ik.accept = [&](const Eigen::VectorXd& s) { return !check.in_collision(s); };
    ik.deadline = std::chrono::steady_clock::now() +
                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                      std::chrono::duration<double>(ho.ik_time));
    const auto qr = solve_ik(*w.m, w.m->arm(api::Hand::kRight), right, w.q, ik);
    if (!qr) continue;
    const auto ql = solve_ik(*w.m, w.m->arm(api::Hand::kLeft), left, qr.value(), ik);
    if (!ql) continue;
    Eigen::VectorXd goal(static_cast<Eigen::Index>(both.variables.size()));
    for (std::size_t k = 0; k < both.variables.size(); ++k)
      goal[static_cast<Eigen::Index>(k)] = ql.value()[both.variables[k]];
    PlannerOptions po = w.planner_options();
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
    rep.explanation = "Handed the " + obj + " from the " + side(*giver) + " hand to the " +
                      side(receiver) + " hand.";
    return;
  }
  rep.explanation = "Could not hand the " + obj + " over: " + why + ".";
}

}  // namespace

TaskPlan plan_task(MotionPlanner& planner, const RobotModel& model, const api::TaskModel& task,
                   const Scene& scene, const ObjectBinding& binding, const Eigen::Isometry3d& table,
                   const Eigen::VectorXd& start, const TaskPlannerOptions& options) {
  if (task.actions.empty())
    throw PlanningError(ErrorKind::kEmptyTask, "task.actions", task.id,
                        "the task model has no actions");
  model.check_state(start, "start");
  // Every object an action names must be in the scene before anything moves.
  for (std::size_t i = 0; i < task.actions.size(); ++i) {
    const auto& a = task.actions[i];
    if (a.object_model.value)
      (void)bound(binding, scene, *a.object_model.value,
                  "action[" + std::to_string(i) + "].object_model");
    if (a.target_object)
      (void)bound(binding, scene, *a.target_object,
                  "action[" + std::to_string(i) + "].target_object");
  }
  Work w{&planner, &model, &table, &options, scene, start, {}, {}, {}, {}, {}, {}};
  if (task.behaviour) {
    const auto& skills = task.behaviour->sub_skills;
    try {
      w.moves = api::guarded_moves(*task.behaviour);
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
  }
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

ExecutionResult execute(const RobotModel& model, const api::TaskModel& task, const Scene& scene,
                        const ObjectBinding& binding, const Eigen::Isometry3d& table,
                        const Eigen::VectorXd& start, const TaskPlan& plan, double tolerance) {
  ExecutionResult out;
  out.scene = scene;
  Eigen::VectorXd q = start;
  auto tool = [&](api::Hand h) {
    return forward_kinematics(model, q)[static_cast<std::size_t>(model.tool_link(h))];
  };
  auto where = [&](const std::string& name) {
    if (const AttachedObject* held = out.scene.attached_object(name))
      return Eigen::Vector3d(
          (forward_kinematics(model, q)[static_cast<std::size_t>(held->link)] * held->object.pose)
              .translation());
    return Eigen::Vector3d(out.scene.object(name).pose.translation());
  };
  // Pours: the container's centre relative to the target's at the end of
  // the tilt (the first pour motion of the action), table frame.
  std::map<int, Eigen::Vector3d> poured;
  for (const TaskMotion& m : plan.motions) {
    if (m.plan) {
      // Every point of the trajectory, in order; held objects are attached
      // to their link and so move with it.
      const Group& g = model.group(m.plan->group);
      const Eigen::MatrixXd& positions = m.plan->trajectory.positions;
      for (Eigen::Index c = 0; c < positions.cols(); ++c)
        for (std::size_t k = 0; k < g.variables.size(); ++k)
          q[g.variables[k]] = positions(static_cast<Eigen::Index>(k), c);
    }
    if (m.kind == MotionKind::kPour && !poured.count(m.action)) {
      const auto& a = task.actions.at(static_cast<std::size_t>(m.action));
      if (a.target_object) {
        const auto it = binding.find(*a.target_object);
        if (it != binding.end() && out.scene.has_object(it->second))
          poured[m.action] = table.linear().transpose() * (where(m.object) - where(it->second));
      }
    }
    apply_fingers(m.fingers, q);
    if (m.attach)
      out.scene.attach(m.object, model.tool_link(m.hand), tool(m.hand), model.hand_links(m.hand));
    if (m.detach) {
      out.scene.detach(m.object, tool(m.hand));
      if (m.receiver)
        out.scene.attach(m.object, model.tool_link(*m.receiver), tool(*m.receiver),
                         model.hand_links(*m.receiver));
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
    if (step.kind == api::StepKind::kPour) {
      // Poured into the reference: the container was over it when tilted.
      c.expected = Eigen::Vector3d::Zero();
      c.error = INFINITY;  // never poured
      for (const int a : step.actions)
        if (poured.count(a)) {
          c.actual = poured.at(a);
          c.error = c.actual.head<2>().norm();
          c.ok = c.error <= tolerance;
        }
    } else if (!out.scene.attached_object(c.object) && !out.scene.attached_object(c.reference)) {
      c.actual = table.linear().transpose() * (out.scene.object(c.object).pose.translation() -
                                               out.scene.object(c.reference).pose.translation());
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
