#pragma once

// Typed errors of pbd::planning. Bad input (a robot file that names a link
// it does not define, a start state in collision, a goal outside the joint
// limits, an unknown object, an empty task) throws PlanningError; expected
// failures (no IK solution, no path within the time budget) are results.

#include <string>
#include <string_view>

#include "pbd/api/error.hpp"

namespace pbd::planning {

/// What kind of bad input a PlanningError reports.
enum class ErrorKind {
  kRobotFile,          ///< a URDF/SRDF file cannot be read or parsed
  kMissingLink,        ///< a link is referred to but not defined
  kMissingJoint,       ///< a joint is referred to but not defined
  kMissingGroup,       ///< a planning group is referred to but not defined
  kBadState,           ///< a joint vector of the wrong size or with non-finite values
  kStartInCollision,   ///< the start state collides (the message names the pair)
  kGoalInCollision,    ///< a joint goal collides (the message names the pair)
  kGoalOutsideLimits,  ///< a joint goal lies outside the joint limits
  kUnknownObject,      ///< a scene object name that is not in the scene
  kUnknownPlanner,     ///< an OMPL planner name pbd does not know
  kEmptyTask,          ///< a task with no actions
  kBadRequest,         ///< any other invalid argument (negative budget, ...)
};

/// snake_case name of a kind ("missing_link", ...).
[[nodiscard]] std::string_view to_string(ErrorKind k) noexcept;

/// Bad input to pbd::planning. An api::InputError (field, value, reason),
/// so services turn it into a 400 like any other input error, plus kind().
class PlanningError : public api::InputError {
 public:
  PlanningError(ErrorKind kind, std::string field, std::string value, const std::string& reason)
      : api::InputError(std::move(field), std::move(value), reason), kind_(kind) {}
  [[nodiscard]] ErrorKind kind() const noexcept { return kind_; }

 private:
  ErrorKind kind_;
};

}  // namespace pbd::planning
