#pragma once

// Behaviour level (Ogawara et al. §4.4-4.6, §6.2): the contact states of a
// demonstration, their DOF transitions along the direction of movement, the
// sub-skills those transitions assign (make-contact and slide, in
// translation or rotation), and their mapping to guarded Cartesian moves.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "pbd/api/behaviour_model.hpp"
#include "pbd/api/task_model.hpp"
#include "pbd/learning/behaviour/contact.hpp"

namespace pbd::learning {

/// Options of the behaviour analysis.
struct BehaviourOptions {
  ContactOptions contact;  ///< contact search tolerances
  DofOptions dof;          ///< DOF analysis tolerances
  /// A contact state must last this many time steps, else it is a passing
  /// state (noise, or crossing a tolerance band) and joins the state before.
  int min_state_steps = 3;
  /// Environment objects that do not move (every pose within 5 contact
  /// tolerances and 0.05 rad of their mean) are analysed at their mean pose:
  /// a tracker's noise on a large fixed object (the table) would otherwise
  /// tilt its whole surface by more than the tolerance at its far end.
  bool average_static_environment = true;
};

/// One contact state: a run of time steps with the same touching objects
/// and the same DOF classes.
struct ContactState {
  int first_step = 0;             ///< first time step of the state
  int last_step = 0;              ///< last time step (inclusive)
  std::vector<int> touching;      ///< indices into ContactDemonstration::environment, ascending
  std::vector<Contact> contacts;  ///< contacts at the middle step
  DofAnalysis dof;                ///< DOF classes at the middle step
};

/// Result of analyse_behaviour.
struct BehaviourAnalysis {
  std::vector<ContactState> states;  ///< in time order; consecutive states differ
  api::BehaviourModel model;         ///< the assigned sub-skills
};

/// Contact states, DOF transitions and sub-skills of a demonstration.
/// At each state change the movement over the state before (of the material
/// point at that state's contact centre, or the centroid when free) gives
/// the direction of movement: translation if the point moved further than
/// the rotation angle times the object radius, else rotation; its axis is
/// the largest component. The DOF class of that axis before and after gives
/// the sub-skill by §4.6: maintaining -> (singular) detaching is a
/// make-contact; maintaining -> singular maintaining is a slide, in
/// translation if the restricted translational DOF grows and the rotational
/// does not, in rotation the other way round, and by the kind of movement if
/// both or neither grow.
/// @throws BehaviourInputError naming the object and step for stamps that
///   do not increase, a pose count that differs from the stamp count, NaN
///   poses, or objects that interpenetrate beyond options.contact.distance_m.
[[nodiscard]] BehaviourAnalysis analyse_behaviour(const ContactDemonstration& demo,
                                                  const BehaviourOptions& options = {});

/// The §4.6 rule for one state change: the DOF class of `axis` (0-2 for
/// x, y, z) of the movement's kind (rotation if `rotational`) before and
/// after. Maintaining -> (singular) detaching: make-contact of that kind;
/// maintaining -> singular maintaining: slide, in translation if only the
/// restricted translational DOF grows, in rotation if only the rotational
/// grows, else of the movement's kind; anything else: none.
/// @throws std::out_of_range if axis is not 0-2.
[[nodiscard]] std::optional<api::SubSkillKind> assign_sub_skill(const DofAnalysis& before,
                                                                const DofAnalysis& after,
                                                                bool rotational, int axis);

/// How far a sub-skill may reach outside the hold it belongs to, s: the
/// glove's and the tracker's clocks and the segmentation's action
/// boundaries differ by a frame or two (a glove frame is 33 ms at 30 Hz).
inline constexpr double kRefineSlackS = 0.05;

/// The hand action of `task` a sub-skill refines: the release that ends the
/// hold of its moved object during which it happened. A hold of an object
/// (matched by ObjectModel::id: SubSkill::moved_object against the actions'
/// object_model) starts with the action that takes it (a grasp, or a pour or
/// hand-over of an object not yet held) and ends with the release of it (its
/// object_model, or, without one, what the releasing hand holds; a hand-over
/// passes the hold to the other hand). The sub-skill refines that release
/// when [start_s, stop_s] lies within [take start, release stop] widened by
/// `slack_s` on both sides: the contacts of an assembly step are made while
/// the object is put down, so the release's place motion is what they refine
/// (the task planner plans them there). nullopt, and the sub-skill refines no
/// action, when no hold of its object contains it: it happened while the
/// object was not held, its object is in no action, or the hold never ends
/// in a release (nothing is put down for it to refine).
[[nodiscard]] std::optional<int> refined_action(const api::TaskModel& task,
                                                const api::SubSkill& sub_skill,
                                                double slack_s = kRefineSlackS);

/// Stores `behaviour` (the sub-skills of the same demonstration, e.g.
/// analyse_behaviour(...).model) with `task` as task.behaviour, every
/// sub-skill's action_index set by refined_action() (an index given before
/// is replaced; nullopt where none matches). Returns how many sub-skills
/// refine an action.
int attach_behaviour(api::TaskModel& task, api::BehaviourModel behaviour,
                     double slack_s = kRefineSlackS);

// The guarded moves and their mapping from sub-skills are api's
// (api/behaviour_model.hpp), so that planning, which may not depend on
// learning, can plan them.
using api::guarded_moves;
using api::GuardedMove;
using api::GuardStop;

}  // namespace pbd::learning
