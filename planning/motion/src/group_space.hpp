#pragma once

// Private to pbd::planning::motion: the OMPL side of a group, set up once
// per group by the MotionPlanner's constructor: the planners by name, the
// state space of the group's joints, and the state and motion validity
// checks that ask the request's GroupChecker.

#include <ompl/base/Planner.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>

#include <Eigen/Core>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "checker_cache.hpp"
#include "group_checker.hpp"
#include "pbd/planning/motion/planner.hpp"
#include "pbd/planning/robot/robot_model.hpp"

namespace pbd::planning::motion_detail {

/// Makes one OMPL planner for a space information.
using Allocator = std::function<ompl::base::PlannerPtr(const ompl::base::SpaceInformationPtr&)>;

/// The OMPL geometric planners pbd makes by name (MotionPlanner::planner_names()).
[[nodiscard]] const std::map<std::string, Allocator>& allocators();

/// `v` with 4 significant digits: messages, and OMPL's string parameters.
[[nodiscard]] std::string fmt(double v);

/// The checker of the request being planned, for the validity checks a
/// group's space information was set up with once (setting new ones would
/// make OMPL set the space up again on every request, a tenth of a
/// millisecond).
using CheckerSlot = std::shared_ptr<GroupChecker*>;

/// A group's OMPL space information, set up once with validity checks that
/// ask the checker in `slot`, its cached collision checker, and the OMPL
/// planner of its last request (with the name and range it was made for):
/// an OMPL planner is made for one space information and cleared between
/// problems, as SimpleSetup does; making and setting one up (its
/// parameters, nearest-neighbour structures, random generator) per request
/// cost about 5 % of a short plan. It keeps the last search's tree until the
/// next one.
struct GroupSpace {
  ompl::base::SpaceInformationPtr si;
  Eigen::VectorXd link_levers;  ///< link_lever_arms() of the group's variables
  std::vector<int> others;      ///< the variables outside the group
  CheckerSlot slot = std::make_shared<GroupChecker*>(nullptr);
  CheckerCache cache;
  ompl::base::PlannerPtr planner;
  std::string planner_name;
  double range = 0;

  /// The planner `o` asks for, cleared, for the problem `pdef`.
  ompl::base::Planner& planner_for(const PlannerOptions& o, const Allocator& allocate,
                                   const ompl::base::ProblemDefinitionPtr& pdef);
};

/// Group `g`'s space: a RealVectorStateSpace of its variables within their
/// limits (rad; m for prismatic joints), its levers, the validity checks.
[[nodiscard]] GroupSpace make_space(const RobotModel& m, const Group& g);

}  // namespace pbd::planning::motion_detail
