#pragma once

// pbd-perception's glue: DDS readers of sessions, stereo frames and
// attention points; a ring buffer of frames per session; a worker thread
// that runs the attention-point analysis (perception/attention.hpp) and the
// scene tracker (perception/scene_tracker.hpp) off the DDS waitset thread,
// so that taking frames never waits for an analysis; writers of object
// reports and the scene.
//
// ObjectReport status: 0 analysed (object_json = api::to_json(ObjectModel),
// label possibly "unknown"), 1 no object region near the attention point,
// 2 frames not available (unknown session, no calibration, the frame before
// stamp_s evicted or never received), 3 analysis error (a frame without
// disparity or table, a picture that cannot be written).

#include <memory>

#include "pbd/common/service.hpp"

namespace pbd::perception_service {

/// The running service's work. Construct in run_service's setup function;
/// stop() in its drain.
class PerceptionNode {
 public:
  /// Creates readers and writers, registers the handlers with `ctx` and
  /// starts the worker (which first trains the object library for the
  /// head rig at 280x200). Throws common::StartupError if the object
  /// catalogue cannot be read.
  explicit PerceptionNode(common::ServiceContext& ctx);
  ~PerceptionNode();
  PerceptionNode(const PerceptionNode&) = delete;
  PerceptionNode& operator=(const PerceptionNode&) = delete;

  /// Finishes the analysis under way and stops the worker (idempotent).
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::perception_service
