// execute(): a plan replayed kinematically (held objects moving with the
// hand, the scene changing at the motions' ends), then each step's relation
// checked.

#include <cmath>
#include <map>

#include "task_work.hpp"

namespace pbd::planning {
namespace {

using task_detail::bound;

// Replays `plan` from q on `scene` (both changed as the motions leave
// them). Returns, per pour action, the container's centre relative to the
// target's at the end of the tilt (the first pour motion of the action),
// table frame.
std::map<int, Eigen::Vector3d> replay(const RobotModel& model, const api::TaskModel& task,
                                      const ObjectBinding& binding, const Eigen::Isometry3d& table,
                                      const TaskPlan& plan, Eigen::VectorXd& q, Scene& scene) {
  auto tool = [&](api::Hand h) {
    return forward_kinematics(model, q)[static_cast<std::size_t>(model.tool_link(h))];
  };
  auto where = [&](const std::string& name) {
    if (const AttachedObject* held = scene.attached_object(name))
      return Eigen::Vector3d(
          (forward_kinematics(model, q)[static_cast<std::size_t>(held->link)] * held->object.pose)
              .translation());
    return Eigen::Vector3d(scene.object(name).pose.translation());
  };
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
        if (it != binding.end() && scene.has_object(it->second))
          poured[m.action] = table.linear().transpose() * (where(m.object) - where(it->second));
      }
    }
    apply_fingers(m.fingers, q);
    if (m.attach)
      scene.attach(m.object, model.tool_link(m.hand), tool(m.hand), model.hand_links(m.hand));
    if (m.detach) {
      scene.detach(m.object, tool(m.hand));
      if (m.receiver)
        scene.attach(m.object, model.tool_link(*m.receiver), tool(*m.receiver),
                     model.hand_links(*m.receiver));
    }
  }
  return poured;
}

// The check of `step` (index s, with a reference object) in the scene
// after execution; `poured` as replay() returns it.
GoalCheck check_step(const api::TaskStep& step, int s, const ObjectBinding& binding,
                     const Eigen::Isometry3d& table, const Scene& scene,
                     const std::map<int, Eigen::Vector3d>& poured, double tolerance) {
  GoalCheck c;
  c.step = s;
  c.object = bound(binding, scene, step.object, "step.object");
  c.reference = bound(binding, scene, *step.relation.reference, "step.relation.reference");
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
  } else if (!scene.attached_object(c.object) && !scene.attached_object(c.reference)) {
    c.actual = table.linear().transpose() * (scene.object(c.object).pose.translation() -
                                             scene.object(c.reference).pose.translation());
    c.error = (c.actual - c.expected).head<2>().norm();
    c.ok = c.error <= tolerance;
  } else {
    c.error = INFINITY;  // still in a hand
  }
  return c;
}

}  // namespace

ExecutionResult execute(const RobotModel& model, const api::TaskModel& task, const Scene& scene,
                        const ObjectBinding& binding, const Eigen::Isometry3d& table,
                        const Eigen::VectorXd& start, const TaskPlan& plan, double tolerance) {
  ExecutionResult out;
  out.scene = scene;
  Eigen::VectorXd q = start;
  const std::map<int, Eigen::Vector3d> poured =
      replay(model, task, binding, table, plan, q, out.scene);
  out.final_state = q;
  out.goal_reached = true;
  for (std::size_t s = 0; s < task.steps.size(); ++s) {
    const api::TaskStep& step = task.steps[s];
    if (!step.relation.reference || step.object.empty()) continue;
    const GoalCheck c =
        check_step(step, static_cast<int>(s), binding, table, out.scene, poured, tolerance);
    out.goal_reached = out.goal_reached && c.ok;
    out.goals.push_back(c);
  }
  return out;
}

}  // namespace pbd::planning
