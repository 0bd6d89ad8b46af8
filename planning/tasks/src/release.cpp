// The release planner: the place the model gives (by the step's relation,
// else the demonstrated position), the Position fallback's spots about it
// (TaskPlannerOptions::place_fallback), and at the model's place the
// behaviour level's guarded place (a transport and one guarded move per
// sub-skill that refines the release) before the plain place (above it,
// then down); then the hand opens and backs off.

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <numbers>

#include "pbd/planning/collision/collision.hpp"
#include "task_work.hpp"

namespace pbd::planning::task_detail {
namespace {

// The step of the abstraction an action belongs to, if any.
const api::TaskStep* step_of(const api::TaskModel& task, int action) {
  for (const auto& s : task.steps)
    if (std::find(s.actions.begin(), s.actions.end(), action) != s.actions.end()) return &s;
  return nullptr;
}

// "make_contact_translation along -z": the kind and the axis the (unit)
// direction is within 60 degrees of, if any.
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

// The guarded moves of the sub-skills `chain` (indices into the task's
// sub-skills) that refine release i, at `xy` (table frame): rotation axes
// move with the place, from the demonstrated one.
std::vector<GuardedMotion> chain_motions(const Work& w, const api::TaskModel& task, int i,
                                         const Eigen::Vector2d& xy, const std::vector<int>& chain) {
  const auto& skills = task.behaviour->sub_skills;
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
  return motions;
}

// Where the held object (`held`, in `hand`) is when the chain `motions`
// starts (root frame): the chain ends at xy (table frame), turned as held,
// the bottom on the contact the last downward translation reached (else on
// the table); back from there by the inverse of each move.
Eigen::Isometry3d chain_start(const Work& w, const api::TaskModel& task, api::Hand hand,
                              const AttachedObject& held, const Eigen::Vector2d& xy,
                              const std::vector<int>& chain,
                              const std::vector<GuardedMotion>& motions) {
  const auto& skills = task.behaviour->sub_skills;
  const Eigen::Isometry3d& table = *w.table;
  double bottom = w.o->place_clearance;
  for (const int k : chain) {
    const api::SubSkill& s = skills[static_cast<std::size_t>(k)];
    // -0.5: the unit direction is nearest to -z (within 60 degrees).
    if (!w.moves[static_cast<std::size_t>(k)].rotation && s.direction.z() < -0.5)
      bottom = s.axis_point.z();
  }
  Eigen::Isometry3d object = w.tool(hand) * held.object.pose;
  object.translation() =
      table * Eigen::Vector3d(xy.x(), xy.y(), bottom + held.object.shape.half_extents().z());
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
  return object;
}

// Plans the chain `motions` for the arm of `hand` holding `obj` from where
// `trial` stands, one guarded move each, committed to trial; why not, or
// nullopt. The robot may not touch anything along the chain but the object
// it holds, which is meant to touch its environment: checked without it.
std::optional<std::string> plan_chain(Work& trial, const api::TaskModel& task, int i,
                                      api::Hand hand, const std::string& obj,
                                      const std::vector<GuardedMotion>& motions) {
  const auto& skills = task.behaviour->sub_skills;
  Scene without = trial.scene;
  without.detach(obj, trial.tool(hand));
  without.remove_object(obj);
  CollisionChecker check = checker(trial, without);
  const std::string group = side(hand) + "_arm";
  const Group& arm = trial.m->group(group);
  GuardedMoveOptions go = trial.o->guarded;
  go.table = *trial.table;
  for (const GuardedMotion& g : motions) {
    const std::string what = "sub-skill " + std::to_string(g.sub_skill) + " (" +
                             words(skills[static_cast<std::size_t>(g.sub_skill)]) + ")";
    api::GuardedMove planned = g.move;
    planned.max_travel = g.travel;
    const auto t0 = std::chrono::steady_clock::now();
    auto seg = plan_guarded_move(*trial.m, group, trial.q, planned, go);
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
  return std::nullopt;
}

// Puts the held `obj` down at `xy` (table frame) by the sub-skills `chain`
// (indices into the task's sub-skills) that refine release i: a transport
// to where they start, then one guarded move each. Commits the motions to w;
// returns why not, or nullopt when done.
std::optional<std::string> guarded_place(Work& w, const api::TaskModel& task, int i, api::Hand hand,
                                         const std::string& obj, const Eigen::Vector2d& xy,
                                         const std::vector<int>& chain) {
  const AttachedObject held = *w.scene.attached_object(obj);  // a copy: w changes below
  const std::vector<GuardedMotion> motions = chain_motions(w, task, i, xy, chain);
  const Eigen::Isometry3d object = chain_start(w, task, hand, held, xy, chain, motions);
  auto transport = w.move(hand, object * held.object.pose.inverse());
  if (!transport)
    return "the " + side(hand) + " hand could not bring the " + obj +
           " to where its sub-skills start (" + transport.error().message + ")";
  Work trial = w;
  trial.add(MotionKind::kTransport, i, hand, obj, std::move(transport.value()));
  if (auto why = plan_chain(trial, task, i, hand, obj, motions)) return why;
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

// The object a release of `a` puts down and the hand that holds it (which
// reports Hand dropped when it is not the model's); nullopt, with rep's
// explanation, when it holds nothing.
std::optional<std::pair<std::string, api::Hand>> released_object(Work& w,
                                                                 const ObjectBinding& binding,
                                                                 int i, const api::HandAction& a,
                                                                 ActionReport& rep) {
  const api::Hand wanted =
      a.hand.value == api::ActionHand::kLeft ? api::Hand::kLeft : api::Hand::kRight;
  const std::string obj = action_object(w, binding, i, a);
  const auto hand = obj.empty() ? std::nullopt : w.holder(obj);
  if (!hand) {
    rep.explanation = "Nothing to release: " +
                      (obj.empty() ? "the " + side(wanted) + " hand holds nothing"
                                   : "the " + obj + " is not held") +
                      ".";
    return std::nullopt;
  }
  if (*hand != wanted && a.hand.value != api::ActionHand::kBoth)
    rep.dropped.push_back({api::AttributeKind::kHand,
                           "the " + side(*hand) + " hand holds the " + obj + " since its grasp"});
  return std::make_pair(obj, *hand);
}

// Where the model puts a released object (table frame), and how to say so.
struct Place {
  Eigen::Vector2d xy;
  std::string where;
  bool by_reference = false;  // by its step's relation to a reference object
};

// By the relation to the reference when the abstraction has one, else at
// the demonstrated position.
Place model_place(const Work& w, const api::TaskModel& task, const ObjectBinding& binding, int i,
                  const api::HandAction& a) {
  Place p{a.position.value.head<2>(), "where it was put down in the demonstration"};
  const api::TaskStep* step = step_of(task, i);
  if (step && step->relation.reference) {
    const std::string& ref =
        bound(binding, w.scene, *step->relation.reference, "step.relation.reference");
    const Eigen::Vector3d ref_table = w.table->inverse() * w.scene.object(ref).pose.translation();
    p.xy = ref_table.head<2>() + step->relation.offset_m.head<2>();
    p.where =
        std::string(api::to_string(step->relation.kind)) + " the " + ref + " as in the task model";
    p.by_reference = true;
  }
  return p;
}

// The spots a release tries (table frame), with the words for each: the
// model's place first; with Position dropped, free spots around it,
// nearest first (TaskPlannerOptions::place_fallback).
struct Spots {
  std::vector<Eigen::Vector2d> at;
  std::vector<std::string> words;
};
Spots release_spots(const Work& w, const api::HandAction& a, const std::string& obj,
                    const Place& place) {
  const PlaceFallbackOptions& o = w.o->place_fallback;
  Spots spots{{place.xy}, {place.where}};
  if (a.priority(api::AttributeKind::kPosition) >= a.priority(api::AttributeKind::kActionSymbol))
    return spots;
  auto ring = [&](const Eigen::Vector2d& c, double r, const std::string& words) {
    for (int k = 0; k < o.ring_spots; ++k) {
      spots.at.push_back(c +
                         r * Eigen::Vector2d(std::cos(2 * k * std::numbers::pi / o.ring_spots),
                                             std::sin(2 * k * std::numbers::pi / o.ring_spots)));
      spots.words.push_back(words);
    }
  };
  // Without a reference, in a rearranged scene: as far from where it was
  // taken here as the demonstration put it from where it was taken there.
  if (!place.by_reference && w.taken_at.count(obj) && w.demo_taken_at.count(obj)) {
    const Eigen::Vector2d offset = (a.position.value - w.demo_taken_at.at(obj)).head<2>();
    const Eigen::Vector2d moved = w.taken_at.at(obj).head<2>() + offset;
    if ((moved - place.xy).norm() > o.moved_apart) {
      const std::string words =
          offset.norm() < o.put_back
              ? "back where it was taken here, as the demonstration put it back where it took it"
              : "where it was taken here, moved " + cm(offset.norm()) + " as in the demonstration";
      spots.at.push_back(moved);
      spots.words.push_back(words);
      ring(moved, o.taken_ring, "near where it was taken");
    }
  }
  for (const double r : o.rings) ring(place.xy, r, "near " + place.where);
  return spots;
}

// The sub-skills that refine release i, in order.
std::vector<int> refining_chain(const api::TaskModel& task, int i) {
  std::vector<int> chain;
  if (task.behaviour)
    for (std::size_t k = 0; k < task.behaviour->sub_skills.size(); ++k)
      if (task.behaviour->sub_skills[k].action_index == i) chain.push_back(static_cast<int>(k));
  return chain;
}

// Without sub-skills: above the place (tool pose `put`), then down onto the
// table; commits the motions to w. False when either cannot be planned
// (`why` says why for the first spot).
bool plain_place(Work& w, int i, api::Hand hand, const std::string& obj,
                 const Eigen::Isometry3d& put, bool first, std::string& why) {
  auto transport = w.move(hand, raised(put, w.o->lift));
  if (!transport) {
    if (first) why = transport.error().message;
    return false;
  }
  Work trial = w;  // place from where the transport ends
  trial.add(MotionKind::kTransport, i, hand, obj, std::move(transport.value()));
  auto place = trial.move(hand, put);
  if (!place) {
    if (first) why = place.error().message;
    return false;
  }
  trial.add(MotionKind::kPlace, i, hand, obj, std::move(place.value()));
  w = std::move(trial);
  return true;
}

// Opens the hand and lets go of `obj`; the hand backs off. Why it could
// not back off, or nullopt.
std::optional<std::string> let_go(Work& w, int i, api::Hand hand, const std::string& obj) {
  TaskMotion open;
  open.kind = MotionKind::kRelease;
  open.action = i;
  open.hand = hand;
  open.object = obj;
  open.fingers = open_fingers(*w.m, hand);
  open.detach = true;
  apply_fingers(open.fingers, w.q);
  w.motions.push_back(std::move(open));
  w.scene.detach(obj, w.tool(hand));
  w.holding.erase(hand);
  w.released[hand] = obj;
  auto retreat = w.move(hand, raised(w.tool(hand), w.o->retreat), obj);
  if (!retreat) return retreat.error().message;
  w.add(MotionKind::kRetreat, i, hand, obj, std::move(retreat.value()));
  return std::nullopt;
}

// The explanation of a release done: where, how, what was dropped.
std::string put_down_words(const api::TaskModel& task, const ActionReport& rep,
                           const std::string& obj, api::Hand hand, const std::string& spot_words,
                           const std::vector<int>& chain, bool guarded,
                           const std::optional<std::string>& no_retreat) {
  std::string s = "Put the " + obj + " down with the " + side(hand) + " hand, " + spot_words;
  if (guarded) {
    s += ", by " + std::string(chain.size() == 1 ? "its sub-skill" : "its sub-skills") +
         " as guarded moves (" + chain_words(task, chain) + ")";
  }
  s += ".";
  for (const auto& d : rep.dropped)
    s += " Dropped " + std::string(api::to_string(d.attribute)) + ": " + d.reason + ".";
  if (rep.behaviour_fallback) s += " " + sentence(*rep.behaviour_fallback);
  if (no_retreat) s += " The hand could not back off: " + *no_retreat + ".";
  return s;
}

}  // namespace

void release(Work& w, const api::TaskModel& task, const ObjectBinding& binding, int i,
             const api::HandAction& a, ActionReport& rep) {
  const auto released = released_object(w, binding, i, a, rep);
  if (!released) return;
  const std::string obj = released->first;
  const api::Hand hand = released->second;
  const AttachedObject held = *w.scene.attached_object(obj);  // a copy: w changes below
  const Place place = model_place(w, task, binding, i, a);
  const Eigen::Isometry3d object_now = w.tool(hand) * held.object.pose;
  auto tool_for = [&](const Eigen::Vector2d& p) {
    Eigen::Isometry3d placed = object_now;
    placed.translation() =
        *w.table *
        Eigen::Vector3d(p.x(), p.y(), held.object.shape.half_extents().z() + w.o->place_clearance);
    return placed * held.object.pose.inverse();
  };
  const Spots spots = release_spots(w, a, obj, place);
  const std::vector<int> chain = refining_chain(task, i);
  std::string why;
  for (std::size_t s = 0; s < spots.at.size(); ++s) {
    const Eigen::Isometry3d put = tool_for(spots.at[s]);
    bool guarded = false;
    if (s == 0 && !chain.empty()) {
      const auto not_guarded = guarded_place(w, task, i, hand, obj, spots.at[s], chain);
      guarded = !not_guarded;
      if (not_guarded) {
        rep.behaviour_fallback = "the " + obj + "'s sub-skills (" + chain_words(task, chain) +
                                 ") could not be planned as guarded moves: " + *not_guarded;
      }
    }
    if (!guarded && !plain_place(w, i, hand, obj, put, s == 0, why)) continue;
    if (s > 0) {
      std::string reason = "the " + obj;
      reason += " could not be put " + place.where;
      reason += " (" + why + "), so it was put " + spots.words[s] + ", ";
      reason += cm((spots.at[s] - place.xy).norm()) + " from the place it could not reach";
      rep.dropped.push_back({api::AttributeKind::kPosition, std::move(reason)});
    }
    const auto no_retreat = let_go(w, i, hand, obj);
    rep.done = true;
    rep.explanation =
        put_down_words(task, rep, obj, hand, spots.words[s], chain, guarded, no_retreat);
    return;
  }
  rep.explanation = "Gave up putting the " + obj + " down " + place.where + ": " + why + ".";
  if (rep.behaviour_fallback) rep.explanation += " " + sentence(*rep.behaviour_fallback);
}

}  // namespace pbd::planning::task_detail
