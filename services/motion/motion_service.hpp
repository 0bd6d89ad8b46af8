#pragma once

// pbd-motion: answers pbd/motion/plan_task. A request names a stored model
// ({"model_id", "version"?}) or carries one ({"model": task model}), plus a
// scene ("current": the latest SceneState from perception, or a
// SceneDescription). The model's objects are bound in the scene, the task is
// planned with the priority fallbacks and checked by kinematic execution
// (pbd::planning::plan_request); the reply carries the plan document and the
// plan is published on rt/pbd/motion/plans (PlanState, keyed by plan_id).
//
// Planning takes seconds: requests are queued (motion.queue_limit) and
// planned one at a time on a worker thread that owns the MotionPlanner, so
// the service thread keeps its heartbeats and takes new requests. Replies
// are written from the worker.

#include <memory>

#include "pbd/common/service.hpp"

namespace pbd::motion_service {

namespace detail {
class MotionNode;
}

/// pbd-motion's service: the plan_task replier, its request queue and the
/// worker thread that plans, on the participant of `ctx`. Constructed
/// inside common::run_service(); throws common::StartupError when the
/// robot, the object catalogue, the planner name or the store is unusable.
class MotionService {
 public:
  explicit MotionService(common::ServiceContext& ctx);
  ~MotionService();
  MotionService(const MotionService&) = delete;
  MotionService& operator=(const MotionService&) = delete;

 private:
  std::unique_ptr<detail::MotionNode> node_;
};

}  // namespace pbd::motion_service
