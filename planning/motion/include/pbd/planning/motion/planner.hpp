#pragma once

// Motion planning with OMPL: one arm (7-DOF; the other arm, the torso, the
// table, the objects and the octomap are obstacles) or both arms (14-DOF,
// for coordinated moves such as a hand-over). RRTConnect by default, any of
// planner_names() by name. Every request runs within a hard time budget that
// covers everything it does (collision set-up, IK, planning, path
// simplification, time parameterisation) and comes back with a Plan or a
// PlanFailure saying why. OMPL stays behind a pimpl.
//
// What the planner adds to plain OMPL + FCL (see tests/bench/planning_bench):
// the straight joint-space line is tried first; collision checks only cover
// pairs the moving joints can change, and are answered by a sphere model of
// the robot where it can (FCL where it cannot); every motion is certified
// collision-free, not sampled (PlannerOptions::certify); and the path is
// shortened before it is timed.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pbd/api/result.hpp"
#include "pbd/planning/collision/scene.hpp"
#include "pbd/planning/motion/trajectory.hpp"
#include "pbd/planning/robot/robot_model.hpp"

namespace pbd::planning {

/// Contacts to ignore while planning: the links (e.g. of a hand) may touch
/// the named scene object (the approach to a grasp, the grasp itself).
struct AllowedContact {
  std::string object;
  std::vector<int> links;
};

struct PlannerOptions {
  std::string planner = "RRTConnect";  ///< one of MotionPlanner::planner_names()
  /// s for the whole request. The planner itself stops at 90 % of it (at
  /// most 50 ms early) and every collision check fails past that, so that
  /// OMPL's uninterruptible steps and the timing of the path fit.
  double time_budget = 1.0;
  double range = 0;  ///< planner step, rad in joint space; 0: OMPL's default
  /// m: with certify off (and for planners that ask where a motion stops),
  /// no point of the robot (or of an object it holds) moves further than
  /// this between two collision checks along a motion.
  double max_displacement = 0.02;
  /// Certify every motion the planner and the shortcuts check: the line is
  /// bisected until the distances at the looked-at states prove that no
  /// point of the robot can reach an obstacle between them (CollisionChecker
  /// ::time_to_contact), so a path is collision-free everywhere, not just
  /// at its checks; the final path is checked once more for lazy planners.
  /// Without it motions are checked at max_displacement spacing only, and a
  /// path may graze an obstacle thinner than that or clip a corner.
  bool certify = true;
  bool try_direct = true;  ///< try the straight line to the goal before planning
  bool simplify = true;    ///< shortcut the planner's path
  std::uint64_t seed = 1;  ///< of pbd's own random choices (OMPL's generator is process-wide)
  TimingOptions timing;
  std::vector<AllowedContact> allowed_contacts;
};

enum class PlanStatus {
  kTimeout,       ///< the time budget ran out before a path was found
  kNoPath,        ///< the planner finished without a path (it proved none, or gave up)
  kNoIkSolution,  ///< no collision-free joint angles reach the goal pose
};
[[nodiscard]] std::string_view to_string(PlanStatus s) noexcept;

struct PlanFailure {
  PlanStatus status = PlanStatus::kNoPath;
  std::string message;  ///< one sentence a person can follow
  double elapsed = 0;   ///< s spent
};

struct Plan {
  std::string group;
  JointTrajectory trajectory;         ///< the group's joints, timed
  std::vector<Eigen::VectorXd> path;  ///< waypoints, group variables (before timing)
  Eigen::VectorXd goal_state;         ///< full robot state at the end
  double planning_time = 0;           ///< s, the whole request
  bool direct = false;                ///< the straight line was collision-free
  std::string planner;                ///< which planner found it ("direct" when none ran)
};

using PlanResult = api::Result<Plan, PlanFailure>;

/// Plans for one robot model. Not thread-safe: it keeps per group, between
/// requests, OMPL's state space, the last request's OMPL planner and its
/// compiled collision checker (taken again by a request of that group
/// with the same scene, allowed contacts and start values of the joints
/// outside the group; the scene's octomap is compared by identity, so a
/// map changed in place is not seen, and kept alive with the checker's
/// copy of the scene until another scene replaces it). plan() and
/// plan_to_pose() must not run concurrently on one planner: use one
/// planner per thread (they share nothing but the const RobotModel).
class MotionPlanner {
 public:
  /// `model` must outlive the planner. Sets up a state space for every
  /// group of the model once (a few milliseconds), so that requests do not
  /// pay for it inside their budgets.
  explicit MotionPlanner(const RobotModel& model);
  ~MotionPlanner();
  MotionPlanner(MotionPlanner&&) noexcept;
  MotionPlanner& operator=(MotionPlanner&&) noexcept;
  MotionPlanner(const MotionPlanner&) = delete;
  MotionPlanner& operator=(const MotionPlanner&) = delete;

  /// From the full state `start` to `goal` (the group's variables, in
  /// Group::variables order); the robot's other joints stay as in `start`.
  /// Throws PlanningError: kMissingGroup, kBadState (sizes, non-finite
  /// values, a start outside the limits), kGoalOutsideLimits,
  /// kStartInCollision, kGoalInCollision (naming the bodies), kUnknownPlanner,
  /// kUnknownObject (allowed contacts), kBadRequest (budget not positive).
  [[nodiscard]] PlanResult plan(const Scene& scene, const std::string& group,
                                const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                                const PlannerOptions& options = {});

  /// To a pose of the group's tip link (root frame): collision-free IK
  /// solutions (seeded from `start`, then restarts), then plan() to the
  /// first that can be reached, all within the budget. Throws as plan().
  [[nodiscard]] PlanResult plan_to_pose(const Scene& scene, const std::string& group,
                                        const Eigen::VectorXd& start,
                                        const Eigen::Isometry3d& target,
                                        const PlannerOptions& options = {});

  /// The OMPL geometric planners pbd can allocate by name.
  [[nodiscard]] static std::vector<std::string> planner_names();

 private:
  struct Impl;
  const RobotModel* model_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::planning
