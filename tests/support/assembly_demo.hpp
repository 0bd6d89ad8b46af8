#pragma once

// sim::AssemblyRecording -> learning::ContactDemonstration (sim may not
// depend on learning, so the conversion lives with the tests), and the task
// model of a recorded assembly with its analysed behaviour attached.

#include "pbd/api/task_model.hpp"
#include "pbd/learning/behaviour/behaviour.hpp"
#include "pbd/learning/behaviour/contact.hpp"
#include "pbd/sim/devices/assembly.hpp"

namespace pbd::test {

inline learning::ObjectTrack to_track(const sim::TrackedObject& o) {
  return {o.id, o.model, learning::Polyhedron::make(o.id, o.shape.vertices, o.shape.faces),
          o.poses};
}

inline learning::ContactDemonstration to_demonstration(const sim::AssemblyRecording& r) {
  learning::ContactDemonstration d{r.stamps_s, to_track(r.moved), {}};
  for (const auto& e : r.environment) d.environment.push_back(to_track(e));
  return d;
}

/// `r` with every pose (measured and true) moved by `d` (m): from the
/// simulator's frame, whose table top is centred at (0.3, 0.1), into a task
/// model's table frame, centred at 0, with d = (-0.3, -0.1, 0).
inline sim::AssemblyRecording moved_by(sim::AssemblyRecording r, const Eigen::Vector3d& d) {
  const auto move = [&](sim::TrackedObject& o) {
    for (auto& p : o.poses) p.pretranslate(d);
    for (auto& p : o.true_poses) p.pretranslate(d);
  };
  move(r.moved);
  for (auto& e : r.environment) move(e);
  return r;
}

/// The task model of a recorded assembly: the right hand takes the moved
/// object with a precision grasp as the recording starts (time stamp 0 to
/// 0.1 s, at its first true position), and releases it where it ends
/// (within 0.2 s before and 0.3 s after the last stamp); one step "move it
/// into `reference`" (offset: its end minus the reference's position), and
/// the recording's analysed behaviour attached (learning::attach_behaviour).
inline api::TaskModel assembly_task(const sim::AssemblyRecording& r,
                                    const std::string& reference = "hole") {
  api::TaskModel t;
  t.id = "assembly";
  t.name = "assembly";
  t.provenance.demonstration_id = "assembly-demo";
  t.objects.push_back({});
  t.objects.back().id = r.moved.model;
  t.objects.back().label = r.moved.model;
  t.objects.push_back({});
  t.objects.back().id = reference;
  t.objects.back().label = reference;
  api::HandAction grasp;
  grasp.action_symbol.value = api::ActionSymbol::kPrecisionGrasp;
  grasp.time_stamp.value = {r.stamps_s.front(), r.stamps_s.front() + 0.1};
  grasp.position.value = r.moved.true_poses.front().translation();
  grasp.object_model.value = r.moved.model;
  api::HandAction release = grasp;
  release.action_symbol.value = api::ActionSymbol::kRelease;
  release.time_stamp.value = {r.stamps_s.back() - 0.2, r.stamps_s.back() + 0.3};
  release.position.value = r.moved.true_poses.back().translation();
  t.actions = {grasp, release};
  Eigen::Vector3d ref = Eigen::Vector3d::Zero();
  for (const auto& e : r.environment)
    if (e.model == reference) {
      ref = e.true_poses.front().translation();
      break;
    }
  api::TaskStep step;
  step.object = r.moved.model;
  step.grasp_symbol = api::ActionSymbol::kPrecisionGrasp;
  step.relation.kind = api::RelationKind::kInto;
  step.relation.reference = reference;
  step.relation.offset_m = release.position.value - ref;
  step.relation.distance_m = step.relation.offset_m.head<2>().norm();
  step.actions = {0, 1};
  t.steps.push_back(step);
  t.reference_object = reference;
  learning::attach_behaviour(t, learning::analyse_behaviour(to_demonstration(r)).model);
  return t;
}

}  // namespace pbd::test
