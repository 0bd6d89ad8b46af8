#include "pbd/planning/tasks/plan_request.hpp"

#include <chrono>
#include <nlohmann/json.hpp>

#include "pbd/api/error.hpp"
#include "pbd/planning/collision/collision.hpp"
#include "pbd/planning/error/error.hpp"

namespace pbd::planning {

namespace {

// An object the scene puts where the robot stands at its start state is the
// scene's fault, not the planner's: throws naming the entry
// ("scene.objects[1]") rather than the planner's "start".
void check_objects_clear_of_start(const RobotModel& robot, const Scene& planning_scene,
                                  const api::SceneDescription& scene,
                                  const Eigen::VectorXd& start) {
  CollisionChecker checker(robot, planning_scene);
  for (const Contact& c : checker.contacts(start, 8)) {
    for (const std::string* body : {&c.first, &c.second}) {
      if (body->rfind("object ", 0) != 0) continue;
      const std::string id = body->substr(7);
      for (std::size_t i = 0; i < scene.objects.size(); ++i) {
        if (scene.objects[i].id != id) continue;
        throw PlanningError(ErrorKind::kStartInCollision,
                            "scene.objects[" + std::to_string(i) + "]", id,
                            "the object overlaps the robot where it stands (" + to_string(c) + ")");
      }
    }
  }
}

}  // namespace

api::Result<PlanOutcome, MatchFailure> plan_request(MotionPlanner& planner,
                                                    const MotionSetup& setup,
                                                    const api::TaskModel& task,
                                                    const api::SceneDescription& scene,
                                                    const std::string& plan_id,
                                                    const std::string& scene_source) {
  using R = api::Result<PlanOutcome, MatchFailure>;
  if (task.actions.empty())
    throw PlanningError(ErrorKind::kEmptyTask, "model.actions", task.id,
                        "the task model has no actions");
  if (task.actions.size() > setup.max_actions)
    throw api::InputError(
        "model.actions", std::to_string(task.actions.size()) + " actions",
        "a plan request may have at most " + std::to_string(setup.max_actions) + " actions");
  const Scene planning_scene = build_scene(scene, *setup.catalog, setup.table);
  check_objects_clear_of_start(*setup.robot, planning_scene, scene, setup.start);
  auto match = match_objects(task, scene, *setup.catalog, setup.match);
  if (!match) return R::fail(match.error());
  const auto t0 = std::chrono::steady_clock::now();
  const TaskPlan plan =
      plan_task(planner, *setup.robot, task, planning_scene, match.value().binding,
                setup.table.pose, setup.start, setup.planner);
  const double planning_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const ExecutionResult run = execute(*setup.robot, task, planning_scene, match.value().binding,
                                      setup.table.pose, setup.start, plan, setup.goal_tolerance);
  PlanRecord rec;
  rec.plan_id = plan_id;
  rec.task = &task;
  rec.match = &match.value();
  rec.plan = &plan;
  rec.execution = &run;
  rec.table = setup.table.pose;
  rec.start = setup.start;
  rec.planning_time_s = planning_s;
  rec.scene_source = scene_source;
  PlanOutcome out;
  out.plan_json = plan_to_json(rec, *setup.robot, setup.json).dump();
  out.complete = plan.complete;
  out.goal_reached = run.goal_reached;
  out.fallbacks = fallback_sentences(task, plan);
  for (const auto& a : plan.actions) out.explanations.push_back(a.explanation);
  out.planning_time_s = planning_s;
  return R::ok(std::move(out));
}

}  // namespace pbd::planning
