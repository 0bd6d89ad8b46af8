#pragma once

// Private to pbd::planning::tasks: the task plan as plan_task() builds it
// (Work: the scene, the robot state and the motions so far) and the
// planners of the actions, a file each: grasps (take()) in
// task_planner.cpp, release.cpp (with the behaviour level's guarded place),
// pour.cpp, hand_over.cpp; execute.cpp replays a plan. Frames: the robot's
// root frame unless named; the task model's positions are in its table
// frame (*Work::table in the root frame). m, rad.

#include <Eigen/Geometry>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "pbd/planning/robot/kinematics.hpp"
#include "pbd/planning/tasks/task_planner.hpp"
#include "words.hpp"

namespace pbd::planning::task_detail {

using detail::cm;
using detail::other;

/// "left", "right".
inline std::string side(api::Hand h) { return std::string(api::to_string(h)); }

/// State of the plan as it is built: the scene as the motions leave it.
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

/// `t` raised by dz (m) along root z.
inline Eigen::Isometry3d raised(const Eigen::Isometry3d& t, double dz) {
  Eigen::Isometry3d r = t;
  r.translation().z() += dz;
  return r;
}

/// The scene object bound to object model `model_id`. Throws PlanningError
/// kUnknownObject naming `field` when none is, or it is not in `scene`.
const std::string& bound(const ObjectBinding& b, const Scene& scene, const std::string& model_id,
                         const std::string& field);

/// The object action i (`a`) acts on: the scene object bound to its object
/// model, or else what the action's hand holds ("" when it holds nothing).
/// Throws as bound() does.
std::string action_object(const Work& w, const ObjectBinding& binding, int i,
                          const api::HandAction& a);

/// Grasps and lifts `obj` for action i (a grasp, or a pour or hand-over of
/// an object not yet held), with the grasp fallbacks; hands that hold
/// something are not used. Adds the dropped attributes to rep; returns the
/// hand on success.
std::optional<api::Hand> take(Work& w, int i, const api::HandAction& a, const std::string& obj,
                              ActionReport& rep);

/// The planners of release, pour and hand-over actions (action i, `a`):
/// each commits its motions to w and fills rep.
void release(Work& w, const api::TaskModel& task, const ObjectBinding& binding, int i,
             const api::HandAction& a, ActionReport& rep);
void pour(Work& w, const ObjectBinding& binding, int i, const api::HandAction& a,
          ActionReport& rep);
void hand_over(Work& w, const ObjectBinding& binding, int i, const api::HandAction& a,
               ActionReport& rep);

}  // namespace pbd::planning::task_detail
