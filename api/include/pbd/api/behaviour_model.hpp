#pragma once

// The behaviour level (how-to-do) of a task model: the sub-skill sequence of
// a demonstration from face-contact transitions (Ogawara et al. §4, §6.2).
// pbd::learning::analyse_behaviour (learning/behaviour.hpp) fills it from
// object trajectories; it is carried through the task-model codecs and the
// model store, so that a task model and its behaviour model are stored
// together, guarded_moves() below turns it into GuardedMoves and
// planning::plan_guarded_move() into a Cartesian segment of the arm's plan
// (planning::plan_task() does both for the sub-skills that refine a release).

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pbd::api {

/// Sub-skills of Ogawara et al. §4.6.
enum class SubSkillKind {
  kMakeContactTranslation = 0,  ///< a maintaining translational DOF becomes (singular) detaching
  kMakeContactRotation = 1,     ///< the same for a rotational DOF
  kSlideTranslation = 2,        ///< a maintaining translational DOF becomes singular maintaining
  kSlideRotation = 3,           ///< the same for a rotational DOF
};
inline constexpr int kSubSkillKindCount = 4;
/// "make_contact_translation", "make_contact_rotation", "slide_translation", "slide_rotation".
[[nodiscard]] std::string_view to_string(SubSkillKind k) noexcept;
/// Parses a name written by to_string; nullopt for any other text.
[[nodiscard]] std::optional<SubSkillKind> sub_skill_kind_from_string(std::string_view s) noexcept;

/// One sub-skill with its parameters.
struct SubSkill {
  SubSkillKind kind = SubSkillKind::kMakeContactTranslation;
  double start_s = 0;  ///< demonstration time the sub-skill starts, s
  double stop_s = 0;   ///< and ends, s (>= start_s)
  /// Direction of motion (translation) or rotation axis (rotation), unit
  /// vector in the table frame.
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
  std::string moved_object;        ///< ObjectModel::id of the manipulated object
  std::string environment_object;  ///< ObjectModel::id (or a name) of the object it touches
  /// Index into TaskModel::actions of the hand action this sub-skill refines, if any.
  std::optional<int> action_index;
  /// Demonstrated travel along `direction`: m for translation, rad for
  /// rotation (>= 0). 0 when unknown (JSON without it).
  double distance = 0;
  /// Rotation: a point on the rotation axis; translation: the centre of the
  /// contact reached (of the contacts there whose normal is against
  /// `direction`, those that stop the motion; of all of them when none is).
  /// Table frame, m.
  Eigen::Vector3d axis_point = Eigen::Vector3d::Zero();
};

/// The sub-skill sequence of one demonstration, in time order (empty when the
/// demonstration has no behaviour-level analysis).
struct BehaviourModel {
  std::vector<SubSkill> sub_skills;
};

/// How a guarded move ends.
enum class GuardStop {
  kContact = 0,  ///< stop when a new contact with the environment object is felt (make-contact)
  kStateChange =
      1,  ///< keep the current contact and stop when the next contact state is reached (slide)
};
/// "contact", "state_change".
[[nodiscard]] std::string_view to_string(GuardStop s) noexcept;

/// A planning-independent motion segment for one sub-skill: a Cartesian
/// move of the held object along a direction (or about an axis) that stops
/// on a contact condition, not at a pose. Planning turns it into a
/// compliant or force-guarded segment of its plan.
struct GuardedMove {
  bool rotation = false;  ///< false: translate along `direction`; true: rotate about it
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  ///< unit vector, table frame
  Eigen::Vector3d axis_point =
      Eigen::Vector3d::Zero();  ///< point on the rotation axis / contact centre, m
  GuardStop stop = GuardStop::kContact;
  double max_travel = 0;           ///< give up after this travel: m (translation) or rad (rotation)
  std::string moved_object;        ///< SubSkill::moved_object
  std::string environment_object;  ///< SubSkill::environment_object (the contact partner)
  int sub_skill = 0;               ///< index into BehaviourModel::sub_skills
};

/// One guarded move per sub-skill, in order: rotation for the rotational
/// kinds, stop on a contact for a make-contact and on the next contact state
/// for a slide. max_travel is the demonstrated travel times `travel_margin`
/// (at least `min_travel` m or rad, so that a sub-skill with no recorded
/// distance still moves). Here rather than in learning so that planning,
/// which may not depend on learning, maps a task model's sub-skills itself.
/// @throws InputError naming "sub_skills[i].direction" if a direction is not a unit vector.
[[nodiscard]] std::vector<GuardedMove> guarded_moves(const BehaviourModel& model,
                                                     double travel_margin = 1.5,
                                                     double min_travel = 0.01);

}  // namespace pbd::api
