#include "pbd/planning/tasks/fallback.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "pbd/planning/error/error.hpp"
#include "pbd/planning/robot/kinematics.hpp"
#include "words.hpp"

namespace pbd::planning {
namespace {

using detail::cm;
using detail::other;

// The grasp type of an action: the recognised robot grasp, else the one
// its symbol suggests (power -> wrap, precision -> precision).
api::RobotGrasp grasp_type(const api::HandAction& a) {
  if (a.robot_grasp) return *a.robot_grasp;
  return a.action_symbol.value == api::ActionSymbol::kPrecisionGrasp ? api::RobotGrasp::kPrecision
                                                                     : api::RobotGrasp::kWrap;
}

struct Attempt {
  std::optional<GraspActionPlan> plan;
  std::string why_not;  // when no plan: for the attribute about to be dropped
};

// Plans approach and grasp with one hand over every grasp candidate, the
// candidates whose pre-grasp is nearest the hand first.
Attempt try_hand(MotionPlanner& planner, const RobotModel& m, const Scene& scene,
                 const SceneObject& obj, api::Hand hand, api::RobotGrasp type,
                 const Eigen::VectorXd& start, const GraspActionOptions& o,
                 std::vector<std::string>& log) {
  const std::string side(api::to_string(hand));
  const std::string arm = side + "_arm";
  auto candidates = grasp_candidates(m, hand, type, obj.shape, o.grasp);
  if (candidates.empty()) {
    return {std::nullopt, "the " + obj.name + " does not fit the " + side + " hand in a " +
                              std::string(api::to_string(type)) + " grasp"};
  }
  const Eigen::Vector3d tool =
      forward_kinematics(m, start)[static_cast<std::size_t>(m.tool_link(hand))].translation();
  std::stable_sort(candidates.begin(), candidates.end(),
                   [&](const GraspCandidate& a, const GraspCandidate& b) {
                     return ((obj.pose * a.pregrasp_in_object).translation() - tool).norm() <
                            ((obj.pose * b.pregrasp_in_object).translation() - tool).norm();
                   });
  int unreachable = 0, unplanned = 0;
  std::string last;
  for (const auto& c : candidates) {
    auto approach =
        planner.plan_to_pose(scene, arm, start, obj.pose * c.pregrasp_in_object, o.planner);
    if (!approach) {
      (approach.error().status == PlanStatus::kNoIkSolution ? unreachable : unplanned) += 1;
      last = approach.error().message;
      continue;
    }
    // The last few centimetres: the hand may touch the object it grasps.
    PlannerOptions touching = o.planner;
    touching.allowed_contacts.push_back({obj.name, m.hand_links(hand)});
    auto grasp = planner.plan_to_pose(scene, arm, approach.value().goal_state,
                                      obj.pose * c.tcp_in_object, touching);
    if (!grasp) {
      (grasp.error().status == PlanStatus::kNoIkSolution ? unreachable : unplanned) += 1;
      last = grasp.error().message;
      continue;
    }
    GraspActionPlan p;
    p.hand = hand;
    p.grasp = c;
    p.approach = std::move(approach.value());
    p.grasp_motion = std::move(grasp.value());
    p.closed_state = p.grasp_motion.goal_state;
    apply_fingers(c.closed_fingers, p.closed_state);
    log.push_back("the " + side + " hand can take the " + obj.name + " with a " +
                  std::string(api::to_string(type)) + " grasp");
    return {std::move(p), ""};
  }
  std::string why = "the " + side + " hand cannot reach the " + obj.name + ": ";
  if (unplanned == 0) {
    why += "no collision-free joint angles of the " + side + " arm reach any of its " +
           std::to_string(candidates.size()) + " " + std::string(api::to_string(type)) + " grasps";
  } else {
    why += "of " + std::to_string(candidates.size()) + " " + std::string(api::to_string(type)) +
           " grasps, " + std::to_string(unreachable) + " are out of reach and " +
           std::to_string(unplanned) + " could not be planned (" + last + ")";
  }
  log.push_back(why);
  return {std::nullopt, why};
}

}  // namespace

GraspActionResult plan_grasp_action(MotionPlanner& planner, const RobotModel& m, const Scene& scene,
                                    const api::HandAction& action, const std::string& object,
                                    const Eigen::Isometry3d& table, const Eigen::VectorXd& start,
                                    const GraspActionOptions& o) {
  if (!api::is_grasp(action.action_symbol.value))
    throw PlanningError(ErrorKind::kBadRequest, "action.action_symbol",
                        std::string(api::to_string(action.action_symbol.value)),
                        "plan_grasp_action plans power and precision grasps only");
  const SceneObject& obj = scene.object(object);  // throws kUnknownObject
  m.check_state(start, "start");
  const api::RobotGrasp type = grasp_type(action);
  const api::Hand wanted =
      action.hand.value == api::ActionHand::kLeft ? api::Hand::kLeft : api::Hand::kRight;

  // Which attributes a grasp can do without, in the order the model's
  // priorities drop them. The time stamp never constrains a plan in a new
  // scene; the action symbol and the object are what the action is.
  std::vector<api::AttributeKind> droppable;
  for (const auto k : action.drop_order()) {
    if (k == api::AttributeKind::kTimeStamp) continue;
    if (k != api::AttributeKind::kPosition && k != api::AttributeKind::kHand) break;
    droppable.push_back(k);
  }

  std::vector<DroppedAttribute> dropped;
  std::vector<std::string> log;
  bool keep_position = true, keep_hand = true;
  // (hand, position kept) already planned for: dropping an attribute adds
  // the options it opens, it does not repeat what failed.
  std::vector<std::pair<api::Hand, bool>> tried;
  const Eigen::Vector3d demonstrated = table * action.position.value;
  const double off = (obj.pose.translation() - demonstrated).head<2>().norm();
  std::string why_not_before;
  for (std::size_t level = 0;; ++level) {
    std::string why_not;
    if (keep_position && off > o.position_tolerance) {
      why_not =
          "the " + object + " is " + cm(off) + " from where it was grasped in the demonstration";
      log.push_back(why_not);
    } else {
      std::vector<api::Hand> hands{wanted};
      if (!keep_hand) hands.push_back(other(wanted));
      std::string reasons;
      for (const api::Hand h : hands) {
        // Without the position constraint nothing else changes for a hand:
        // one that failed with it fails without it too.
        if (std::find(tried.begin(), tried.end(), std::make_pair(h, false)) != tried.end() ||
            std::find(tried.begin(), tried.end(), std::make_pair(h, true)) != tried.end())
          continue;
        tried.emplace_back(h, keep_position);
        if (const auto busy = o.holding.find(h); busy != o.holding.end()) {
          const std::string why =
              "the " + std::string(api::to_string(h)) + " hand holds the " + busy->second;
          log.push_back(why);
          reasons += (reasons.empty() ? "" : "; ") + why;
          continue;
        }
        Attempt a = try_hand(planner, m, scene, obj, h, type, start, o, log);
        if (a.plan) {
          a.plan->dropped = dropped;
          a.plan->log = log;
          return GraspActionResult::ok(std::move(*a.plan));
        }
        reasons += (reasons.empty() ? "" : "; ") + a.why_not;
      }
      why_not = reasons.empty() ? why_not_before : reasons;
    }
    why_not_before = why_not;
    if (level >= droppable.size()) break;
    const api::AttributeKind next = droppable[level];
    dropped.push_back({next, why_not});
    (next == api::AttributeKind::kPosition ? keep_position : keep_hand) = false;
    log.push_back("dropped " + std::string(api::to_string(next)) + " (priority " +
                  std::to_string(action.priority(next)) + ")");
  }
  std::string reason =
      "gave up grasping the " + object + ": " + (log.empty() ? std::string("no plan") : log.back());
  return GraspActionResult::fail(
      GraspActionFailure{std::move(reason), std::move(dropped), std::move(log)});
}

std::string explain(const GraspActionPlan& p, const std::string& object) {
  std::string s = std::string(api::to_string(p.grasp.type)) + " grasp of the " + object +
                  " with the " + std::string(api::to_string(p.hand)) + " hand";
  if (p.dropped.empty()) return s + ", exactly as the task model says.";
  s += ". Dropped: ";
  for (std::size_t i = 0; i < p.dropped.size(); ++i)
    s += (i ? "; " : "") + std::string(api::to_string(p.dropped[i].attribute)) + ", because " +
         p.dropped[i].reason;
  return s + ".";
}

}  // namespace pbd::planning
