#include "pbd/planning/error/error.hpp"

namespace pbd::planning {

std::string_view to_string(ErrorKind k) noexcept {
  switch (k) {
    case ErrorKind::kRobotFile:
      return "robot_file";
    case ErrorKind::kMissingLink:
      return "missing_link";
    case ErrorKind::kMissingJoint:
      return "missing_joint";
    case ErrorKind::kMissingGroup:
      return "missing_group";
    case ErrorKind::kBadState:
      return "bad_state";
    case ErrorKind::kStartInCollision:
      return "start_in_collision";
    case ErrorKind::kGoalInCollision:
      return "goal_in_collision";
    case ErrorKind::kGoalOutsideLimits:
      return "goal_outside_limits";
    case ErrorKind::kUnknownObject:
      return "unknown_object";
    case ErrorKind::kUnknownPlanner:
      return "unknown_planner";
    case ErrorKind::kEmptyTask:
      return "empty_task";
    case ErrorKind::kBadRequest:
      return "bad_request";
  }
  return "unknown";
}

}  // namespace pbd::planning
