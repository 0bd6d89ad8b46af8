// The pour planner: the container brought upright over its target (turned
// about its axis as the arm can), tilted towards any side and back
// (TaskPlannerOptions::pour, pour_tilt); a target the other hand holds is
// poured over where it is held, else brought to a meeting point first; a
// container no hand holds is taken first, by the other arm (Hand dropped)
// when the first cannot pour.

#include <algorithm>
#include <array>

#include "task_work.hpp"

namespace pbd::planning::task_detail {
namespace {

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

// Reports the pour done by hand h (its explanation after `before`, the
// grasp's); a hand other than the model's, for which nothing dropped Hand,
// holds the container since its grasp.
void pour_done(ActionReport& rep, const api::HandAction& a, const std::string& src,
               const std::string& tgt, api::Hand h, const std::string& before) {
  rep.done = true;
  rep.explanation = before + (before.empty() ? "" : " ") + "Poured from the " + src + " into the " +
                    tgt + " with the " + side(h) + " hand.";
  if (a.hand.value != api::action_hand(h) && a.hand.value != api::ActionHand::kBoth &&
      std::none_of(rep.dropped.begin(), rep.dropped.end(), [](const DroppedAttribute& d) {
        return d.attribute == api::AttributeKind::kHand;
      }))
    rep.dropped.push_back({api::AttributeKind::kHand,
                           "the " + side(h) + " hand holds the " + src + " since its grasp"});
}

// With Hand dropped (the first hand's `why`), the other arm `o` takes `src`
// from where `before` stands and pours; on success w and rep are its, else
// `why` gets its reason too.
bool other_arm_pours(Work& w, ActionReport& rep, const Work& before, const ActionReport& first,
                     int i, const api::HandAction& a, const std::string& src,
                     const std::string& tgt, api::Hand o, std::string& why) {
  Work retry = before;
  ActionReport r2 = first;
  r2.dropped.push_back({api::AttributeKind::kHand, why});
  api::HandAction forced = a;
  forced.hand.value = api::action_hand(o);
  forced.set_priority(api::AttributeKind::kHand, api::kMaxPriority);  // this time the hand stays
  const auto h2 = take(retry, i, forced, src, r2);
  if (!h2) {
    why = why + "; " + r2.explanation;
    return false;
  }
  const auto why2 = pour_held(retry, i, *h2, src, tgt);
  if (why2) {
    why = why + "; " + *why2;
    return false;
  }
  w = std::move(retry);
  rep = std::move(r2);
  pour_done(rep, a, src, tgt, *h2, rep.explanation);
  return true;
}

}  // namespace

void pour(Work& w, const ObjectBinding& binding, int i, const api::HandAction& a,
          ActionReport& rep) {
  const std::string src = action_object(w, binding, i, a);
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
  if (const auto hand = w.holder(src)) {
    const auto why = pour_held(w, i, *hand, src, tgt);
    if (!why) return pour_done(rep, a, src, tgt, *hand, "");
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
  if (!why) return pour_done(rep, a, src, tgt, *hand, rep.explanation);
  // The hand that took it cannot pour: with Hand dropped, the other arm
  // takes it and pours, if it is free and has not failed already.
  const api::Hand o = other(*hand);
  const bool hand_dropped = std::any_of(
      rep.dropped.begin(), rep.dropped.end(),
      [](const DroppedAttribute& d) { return d.attribute == api::AttributeKind::kHand; });
  if (!hand_dropped && !before.holding.count(o) &&
      a.priority(api::AttributeKind::kHand) < a.priority(api::AttributeKind::kActionSymbol) &&
      other_arm_pours(w, rep, before, first, i, a, src, tgt, o, *why))
    return;
  w = before;  // nothing of this action happens
  const auto kept = rep.dropped;
  rep = first;
  rep.dropped = kept;
  rep.explanation = "Could not pour from the " + src + " into the " + tgt + ": " + *why + ".";
}

}  // namespace pbd::planning::task_detail
