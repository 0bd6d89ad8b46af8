#include "pbd/planning/tasks/plan_json.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "pbd/api/scene.hpp"

namespace pbd::planning {
namespace {

using nlohmann::json;

double round_to(double v, double scale) { return std::round(v * scale) / scale; }

json numbers(const Eigen::Ref<const Eigen::VectorXd>& v, double scale) {
  json a = json::array();
  for (const double x : v) a.push_back(round_to(x, scale));
  return a;
}
json vec3(const Eigen::Vector3d& v) {
  return json::array({round_to(v.x(), 1e5), round_to(v.y(), 1e5), round_to(v.z(), 1e5)});
}

// builtin_interfaces/Duration.
json duration(double t) {
  const std::int64_t ns = std::llround(t * 1e9);
  return {{"sec", ns / 1'000'000'000}, {"nanosec", ns % 1'000'000'000}};
}

// Whether point i is a waypoint of the planned path: time_parameterise()
// comes to rest there.
bool at_rest(const JointTrajectory& t, std::size_t i) {
  return (t.velocities.col(static_cast<Eigen::Index>(i)).array() == 0).all();
}

// Indices of the points kept, ascending: `max_points` evenly spread in time
// (first and last always) and every waypoint, so that the straight
// joint-space segments between the kept waypoints are the planned path.
std::vector<std::size_t> kept_points(const JointTrajectory& t, int max_points) {
  const std::size_t n = t.size();
  std::vector<std::size_t> keep;
  if (max_points <= 0 || n <= static_cast<std::size_t>(max_points)) {
    for (std::size_t i = 0; i < n; ++i) keep.push_back(i);
    return keep;
  }
  const double total = t.duration();
  std::size_t next = 0;
  for (int k = 0; k < max_points; ++k) {
    const double target = total * k / (max_points - 1);
    std::size_t i = next;
    while (i + 1 < n && t.time_from_start[i + 1] <= target) ++i;
    if (k == max_points - 1) i = n - 1;
    if (keep.empty() || i != keep.back()) keep.push_back(i);
    next = i + 1 < n ? i + 1 : i;
  }
  for (std::size_t i = 0; i < n; ++i)
    if (at_rest(t, i)) keep.push_back(i);
  std::sort(keep.begin(), keep.end());
  keep.erase(std::unique(keep.begin(), keep.end()), keep.end());
  return keep;
}

json trajectory(const JointTrajectory& t, const PlanJsonOptions& o) {
  const double scale = std::pow(10.0, o.digits);
  json points = json::array();
  for (const std::size_t i : kept_points(t, o.max_points)) {
    const auto c = static_cast<Eigen::Index>(i);
    points.push_back({{"positions", numbers(t.positions.col(c), scale)},
                      {"velocities", numbers(t.velocities.col(c), scale)},
                      {"time_from_start", duration(t.time_from_start[i])}});
  }
  return {{"header", {{"frame_id", t.frame_id}}},
          {"joint_names", t.joint_names},
          {"points", std::move(points)},
          {"total_points", t.size()},
          {"duration_s", round_to(t.duration(), 1e4)}};
}

json fingers(const RobotModel& m, const std::vector<std::pair<int, double>>& f) {
  json names = json::array(), pos = json::array();
  for (const auto& [v, q] : f) {
    names.push_back(m.variable_joint(v).name);
    pos.push_back(round_to(q, 1e5));
  }
  return {{"joint_names", std::move(names)}, {"positions", std::move(pos)}};
}

json motion(const TaskMotion& t, const RobotModel& m, const PlanJsonOptions& o) {
  json j{{"kind", std::string(to_string(t.kind))},
         {"hand", std::string(api::to_string(t.hand))},
         {"object", t.object},
         {"attach", t.attach},
         {"detach", t.detach},
         {"receiver", t.receiver ? json(std::string(api::to_string(*t.receiver))) : json(nullptr)},
         {"fingers", fingers(m, t.fingers)},
         {"sub_skill", nullptr}};
  if (t.guarded) {
    const GuardedMotion& g = *t.guarded;
    j["sub_skill"] = {{"index", g.sub_skill},
                      {"kind", std::string(api::to_string(g.kind))},
                      {"rotation", g.move.rotation},
                      {"direction", vec3(g.move.direction)},
                      {"axis_point", vec3(g.move.axis_point)},
                      {"stop", std::string(api::to_string(g.move.stop))},
                      {"travel", round_to(g.travel, 1e5)},
                      {"max_travel", round_to(g.move.max_travel, 1e5)},
                      {"environment_object", g.move.environment_object}};
  }
  if (t.plan) {
    j["group"] = t.plan->group;
    j["planner"] = t.plan->planner;
    j["planning_time_s"] = round_to(t.plan->planning_time, 1e4);
    j["trajectory"] = trajectory(t.plan->trajectory, o);
  } else {
    j["group"] = nullptr;
    j["planner"] = nullptr;
    j["planning_time_s"] = 0.0;
    j["trajectory"] = nullptr;
  }
  return j;
}

std::string symbol_and_hand(const api::HandAction& a) {
  return std::string(api::to_string(a.action_symbol.value)) + ", " +
         std::string(api::to_string(a.hand.value)) + " hand";
}

}  // namespace

std::vector<std::string> fallback_sentences(const api::TaskModel& task, const TaskPlan& plan) {
  std::vector<std::string> out;
  for (const auto& r : plan.actions) {
    const auto& a = task.actions.at(static_cast<std::size_t>(r.action));
    for (const auto& d : r.dropped)
      out.push_back("action " + std::to_string(r.action) + " (" + symbol_and_hand(a) +
                    "): dropped " + std::string(api::to_string(d.attribute)) + ": " + d.reason);
    if (r.behaviour_fallback)
      out.push_back("action " + std::to_string(r.action) + " (" + symbol_and_hand(a) +
                    "): " + *r.behaviour_fallback);
  }
  return out;
}

json plan_to_json(const PlanRecord& rec, const RobotModel& m, const PlanJsonOptions& o) {
  const api::TaskModel& task = *rec.task;
  const TaskPlan& plan = *rec.plan;
  json binding = json::array();
  for (const auto& b : rec.match->objects)
    binding.push_back({{"model_object", b.model_object},
                       {"label", b.label},
                       {"scene_object", b.scene_object},
                       {"hue_distance", round_to(b.hue_distance, 1e4)},
                       {"size_difference", round_to(b.size_difference, 1e4)}});
  json actions = json::array();
  for (const auto& r : plan.actions) {
    const auto& a = task.actions.at(static_cast<std::size_t>(r.action));
    json dropped = json::array();
    for (const auto& d : r.dropped)
      dropped.push_back(
          {{"attribute", std::string(api::to_string(d.attribute))}, {"reason", d.reason}});
    json motions = json::array();
    std::optional<api::Hand> used;
    for (const auto& t : plan.motions)
      if (t.action == r.action) {
        if (!used) used = t.hand;
        motions.push_back(motion(t, m, o));
      }
    actions.push_back(
        {{"index", r.action},
         {"symbol", std::string(api::to_string(r.symbol))},
         {"hand", std::string(api::to_string(a.hand.value))},
         {"hand_used", used ? json(std::string(api::to_string(*used))) : json(nullptr)},
         {"object_model", a.object_model.value ? json(*a.object_model.value) : json(nullptr)},
         {"done", r.done},
         {"dropped", std::move(dropped)},
         {"explanation", r.explanation},
         {"behaviour_fallback", r.behaviour_fallback ? json(*r.behaviour_fallback) : json(nullptr)},
         {"motions", std::move(motions)}});
  }
  json execution = nullptr;
  if (rec.execution != nullptr) {
    json goals = json::array();
    for (const auto& g : rec.execution->goals)
      goals.push_back(
          {{"step", g.step},
           {"object", g.object},
           {"reference", g.reference},
           {"expected", vec3(g.expected)},
           {"actual", vec3(g.actual)},
           {"error_m", std::isfinite(g.error) ? json(round_to(g.error, 1e5)) : json(nullptr)},
           {"ok", g.ok}});
    execution = {{"goal_reached", rec.execution->goal_reached}, {"goals", std::move(goals)}};
  }
  double duration = 0;
  for (const auto& t : plan.motions)
    if (t.plan) duration += t.plan->trajectory.duration();
  return {{"format", std::string(kPlanFormat)},
          {"format_version", kPlanFormatVersion},
          {"plan_id", rec.plan_id},
          {"model", {{"id", task.id}, {"version", task.version}, {"name", task.name}}},
          {"scene_source", rec.scene_source},
          {"robot",
           {{"name", m.name()},
            {"frame_id", "base_link"},
            {"start_state",
             {{"joint_names", m.variable_names()}, {"positions", numbers(rec.start, 1e5)}}}}},
          {"table_pose", api::to_json(rec.table)},
          {"binding", std::move(binding)},
          {"complete", plan.complete},
          {"fallbacks", fallback_sentences(task, plan)},
          {"actions", std::move(actions)},
          {"execution", std::move(execution)},
          {"planning_time_s", round_to(rec.planning_time_s, 1e4)},
          {"duration_s", round_to(duration, 1e4)},
          {"max_points", o.max_points}};
}

}  // namespace pbd::planning
