#pragma once

// Abstraction of a task model (Ekvall & Kragic §I.A "Abstraction", §VI.A and
// Table I): the hand actions become steps "move X with grasp G, <relation>";
// the first moved object goes to the centre and becomes the reference, and
// every later placement is described relative to it (behind, in front of,
// left of, right of, on, into) with its offset and distance; a pour pours
// into the object it was poured into.

#include <string>
#include <vector>

#include "pbd/api/task_model.hpp"

namespace pbd::learning {

/// Settings of the abstraction.
struct AbstractionOptions {
  /// A placement within this horizontal distance of the reference's
  /// placement (or within the reference's half dimensions, if larger) is on
  /// or into it rather than beside it, m.
  double footprint_m = 0.06;
  /// Inside the footprint, a placement released at least this much higher
  /// than the reference was released is "on" it; lower, "into" it, m.
  double stack_height_m = 0.03;
};

/// The relation of a placement at `placement` to a reference placed at
/// `reference` (both the hand at release, table frame, m; the reference's
/// dimensions may be zero when unknown). Beside it, the larger horizontal
/// offset decides: +y behind, -y in front of, +x right of, -x left of (as
/// the demonstrator sees it).
[[nodiscard]] api::RelationKind classify_placement(const Eigen::Vector3d& placement,
                                                   const Eigen::Vector3d& reference,
                                                   const Eigen::Vector3d& reference_dimensions,
                                                   const AbstractionOptions& options = {});

/// Fills model.steps and model.reference_object from the actions: a grasp
/// (or any action that takes an object) followed by the same hand's release
/// is a move; a pour is a pour into its target object; a two-hand hand-over
/// is a hand-over step (the taker's later release is the move that places
/// the object). Actions without an object model still make steps (object
/// ""). Replaces any steps already there.
void abstract_task(api::TaskModel& model, const AbstractionOptions& options = {});

/// One step in words, as in Table I: "Move cup with precision grasp, behind
/// plate", "Move plate with wrap grasp to the centre", "Pour soda into cup",
/// "Hand over cup". The grasp is the robot grasp when known, else the glove's
/// power or precision grasp; the object is its label ("object" when none).
[[nodiscard]] std::string describe(const api::TaskStep& step, const api::TaskModel& model);

/// The whole abstraction, one numbered line a step ("1. Move plate ...").
[[nodiscard]] std::vector<std::string> describe(const api::TaskModel& model);

}  // namespace pbd::learning
