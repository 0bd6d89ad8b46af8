// The hand-over planner: the giver (taking the object first if no hand
// holds it), both hands meeting over the table at the first meeting point
// both arms reach (TaskPlannerOptions::hand_over), planned as one both_arms
// motion, the object passed, the giver backing off.

#include <algorithm>
#include <chrono>

#include "pbd/planning/collision/collision.hpp"
#include "task_work.hpp"

namespace pbd::planning::task_detail {
namespace {

// The object a hand-over of `a` passes (into `obj`) and the hand that
// gives it, which takes it first when no hand holds it yet (with the
// grasp's fallbacks: Position, then Hand, the other arm); nullopt, with
// rep's explanation, when there is nothing to hand over.
std::optional<api::Hand> giver_of(Work& w, const ObjectBinding& binding, int i,
                                  const api::HandAction& a, ActionReport& rep, std::string& obj) {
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
    giver = take(w, i, a, obj, rep);
    if (!giver) {
      rep.explanation = "Could not take the " + obj + " to hand it over: " + rep.explanation;
      return std::nullopt;
    }
  }
  if (!giver) rep.explanation = "Nothing to hand over: the object is not held.";
  return giver;
}

// Both arms' joint values (both_arms) with the hands at `at` (root frame),
// palms facing, each `gap` from it along root y, free by `check`; nullopt
// when IK finds none within TaskPlannerOptions::hand_over.ik_time.
std::optional<Eigen::VectorXd> meeting_state(const Work& w, const Eigen::Vector3d& at, double gap,
                                             CollisionChecker& check) {
  // Tool frames whose z axes (the palms' normals) face each other: the
  // right tool's along +y (towards the left hand), the left one's along -y.
  const Eigen::Matrix3d to_left = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, 1, 0, -1, 0).finished();
  const Eigen::Matrix3d to_right = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, -1, 0, 1, 0).finished();
  Eigen::Isometry3d right = Eigen::Isometry3d::Identity(), left = Eigen::Isometry3d::Identity();
  right.linear() = to_left;
  right.translation() = at - Eigen::Vector3d(0, gap, 0);
  left.linear() = to_right;
  left.translation() = at + Eigen::Vector3d(0, gap, 0);
  IkOptions ik;
  ik.accept = [&](const Eigen::VectorXd& s) { return !check.in_collision(s); };
  ik.deadline = std::chrono::steady_clock::now() +
                std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                    std::chrono::duration<double>(w.o->hand_over.ik_time));
  const auto qr = solve_ik(*w.m, w.m->arm(api::Hand::kRight), right, w.q, ik);
  if (!qr) return std::nullopt;
  const auto ql = solve_ik(*w.m, w.m->arm(api::Hand::kLeft), left, qr.value(), ik);
  if (!ql) return std::nullopt;
  const Group& both = w.m->group("both_arms");
  Eigen::VectorXd goal(static_cast<Eigen::Index>(both.variables.size()));
  for (std::size_t k = 0; k < both.variables.size(); ++k)
    goal[static_cast<Eigen::Index>(k)] = ql.value()[both.variables[k]];
  return goal;
}

// Commits the hand-over motion `meet`: the giver opens, the receiver holds
// `obj`, and the giver backs off along its palm's normal (if it can).
void pass_over(Work& w, int i, api::Hand giver, api::Hand receiver, const std::string& obj,
               Plan meet) {
  w.add(MotionKind::kHandOver, i, giver, obj, std::move(meet));
  TaskMotion& t = w.motions.back();
  t.receiver = receiver;
  t.detach = true;
  t.fingers = open_fingers(*w.m, giver);
  apply_fingers(t.fingers, w.q);
  w.scene.detach(obj, w.tool(giver));
  w.scene.attach(obj, w.m->tool_link(receiver), w.tool(receiver), w.m->hand_links(receiver));
  w.holding.erase(giver);
  w.holding[receiver] = obj;
  const Eigen::Isometry3d g = w.tool(giver);
  auto away = w.move(giver, Eigen::Translation3d(-w.o->retreat * g.linear().col(2)) * g, obj);
  if (away) w.add(MotionKind::kRetreat, i, giver, obj, std::move(away.value()));
}

}  // namespace

void hand_over(Work& w, const ObjectBinding& binding, int i, const api::HandAction& a,
               ActionReport& rep) {
  std::string obj;
  const auto giver = giver_of(w, binding, i, a, rep, obj);
  if (!giver) return;
  const api::Hand receiver = other(*giver);
  // The hands meet over the table, palms facing, the object between them.
  const HandOverOptions& o = w.o->hand_over;
  const double gap = std::max(
      o.min_gap, w.scene.attached_object(obj)->object.shape.bounding_radius() + o.gap_margin);
  CollisionChecker check(*w.m, w.scene);
  check.allow_contact(obj, w.m->hand_links(receiver));
  for (const auto& c : w.planner_options().allowed_contacts) check.allow_contact(c.object, c.links);
  std::string why = "no place above the table where both hands meet";
  for (const Eigen::Vector3d& offset : o.meeting_points) {
    const auto goal = meeting_state(w, w.table->translation() + offset, gap, check);
    if (!goal) continue;
    PlannerOptions po = w.planner_options();
    po.allowed_contacts.push_back({obj, w.m->hand_links(receiver)});
    auto meet = w.planner->plan(w.scene, "both_arms", w.q, *goal, po);
    if (!meet) {
      why = meet.error().message;
      continue;
    }
    pass_over(w, i, *giver, receiver, obj, std::move(meet.value()));
    rep.done = true;
    rep.explanation = "Handed the " + obj + " from the " + side(*giver) + " hand to the " +
                      side(receiver) + " hand.";
    return;
  }
  rep.explanation = "Could not hand the " + obj + " over: " + why + ".";
}

}  // namespace pbd::planning::task_detail
