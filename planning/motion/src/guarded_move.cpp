#include "pbd/planning/motion/guarded_move.hpp"

#include <cmath>

#include "pbd/api/format.hpp"
#include "pbd/planning/error/error.hpp"

namespace pbd::planning {

namespace {

std::string number(double x) { return api::format_number("%g", x); }

// Throws PlanningError kBadRequest for a group that is not one chain, a
// direction that is not a unit vector, a non-finite axis point, a travel
// or step that is not positive; and as check_state() for `start`. Returns
// the step (m or rad).
double checked_step(const RobotModel& model, const Group& g, const std::string& group,
                    const Eigen::VectorXd& start, const api::GuardedMove& move,
                    const GuardedMoveOptions& options) {
  if (g.tip_link < 0)
    throw PlanningError(ErrorKind::kBadRequest, "group", group, "a guarded move needs one chain");
  model.check_state(start, "start");
  if (!move.direction.allFinite() || std::abs(move.direction.norm() - 1.0) > 1e-6) {
    throw PlanningError(ErrorKind::kBadRequest, "move.direction",
                        number(move.direction.norm()) + " long", "must be a unit vector");
  }
  if (!move.axis_point.allFinite()) {
    throw PlanningError(ErrorKind::kBadRequest, "move.axis_point", "non-finite", "must be finite");
  }
  if (!(move.max_travel > 0) || !std::isfinite(move.max_travel)) {
    throw PlanningError(ErrorKind::kBadRequest, "move.max_travel", number(move.max_travel),
                        "must be > 0");
  }
  const double step = move.rotation ? options.rotation_step_rad : options.translation_step_m;
  if (!(step > 0) || !(options.max_joint_step_rad > 0)) {
    throw PlanningError(ErrorKind::kBadRequest,
                        move.rotation ? "rotation_step_rad" : "translation_step_m", number(step),
                        "steps must be > 0");
  }
  return step;
}

}  // namespace

api::Result<GuardedSegment, GuardedMoveFailure> plan_guarded_move(
    const RobotModel& model, const std::string& group, const Eigen::VectorXd& start,
    const api::GuardedMove& move, const GuardedMoveOptions& options) {
  using R = api::Result<GuardedSegment, GuardedMoveFailure>;
  const Group& g = model.group(group);
  const double step = checked_step(model, g, group, start, move, options);

  // The move in the root frame: the direction turns with the table, the
  // axis point moves with it.
  const Eigen::Vector3d dir = options.table.linear() * move.direction;
  const Eigen::Vector3d point = options.table * move.axis_point;
  const Eigen::Isometry3d tool0 =
      forward_kinematics(model, start)[static_cast<std::size_t>(g.tip_link)];
  // The tool after travel s: the rigid motion of the held object applied to
  // the hand that holds it.
  const auto tool_at = [&](double s) {
    Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
    if (move.rotation) {
      m = Eigen::Translation3d(point) * Eigen::AngleAxisd(s, dir) * Eigen::Translation3d(-point);
    } else {
      m.translation() = s * dir;
    }
    return m * tool0;
  };

  const int steps = static_cast<int>(std::ceil(move.max_travel / step - 1e-9));
  GuardedSegment seg;
  seg.move = move;
  std::vector<Eigen::VectorXd> waypoints;
  waypoints.reserve(static_cast<std::size_t>(steps) + 1);
  seg.tool_poses.reserve(static_cast<std::size_t>(steps) + 1);
  const auto arm_part = [&](const Eigen::VectorXd& q) {
    Eigen::VectorXd v(static_cast<Eigen::Index>(g.variables.size()));
    for (std::size_t i = 0; i < g.variables.size(); ++i)
      v(static_cast<Eigen::Index>(i)) = q(g.variables[i]);
    return v;
  };
  Eigen::VectorXd q = start;
  waypoints.push_back(arm_part(q));
  seg.tool_poses.push_back(tool0);
  const char* unit = move.rotation ? " rad" : " m";
  IkOptions ik_options = options.ik;
  ik_options.max_attempts = 1;
  for (int k = 1; k <= steps; ++k) {
    const double s = std::min(move.max_travel, k * step);
    const double reached = std::min(move.max_travel, (k - 1) * step);
    const Eigen::Isometry3d target = tool_at(s);
    const auto ik = solve_ik(model, g, target, q, ik_options);
    if (!ik) {
      return R::fail({reached, "the " + group + " cannot follow the guarded move past " +
                                   number(reached) + unit + " of " + number(move.max_travel) +
                                   unit + ": " + ik.error().message});
    }
    const Eigen::VectorXd& next = ik.value();
    const double jump = (arm_part(next) - arm_part(q)).cwiseAbs().maxCoeff();
    if (jump > options.max_joint_step_rad) {
      return R::fail({reached, "the " + group + " would have to jump " + number(jump) +
                                   " rad in one step at " + number(reached) + unit +
                                   " of the guarded move: it cannot follow the line there"});
    }
    q = next;
    waypoints.push_back(arm_part(q));
    seg.tool_poses.push_back(target);
  }
  std::vector<std::string> names;
  names.reserve(g.variables.size());
  for (int v : g.variables) names.push_back(model.variable_joint(v).name);
  seg.trajectory = time_parameterise(names, waypoints, arm_part(model.max_velocity()),
                                     arm_part(model.max_acceleration()), options.timing);
  seg.end_state = q;
  return R::ok(std::move(seg));
}

}  // namespace pbd::planning
