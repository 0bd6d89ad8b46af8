#pragma once

// Scripted task demonstrations for the glove simulator: the papers' tasks
// (the pour of Ogawara et al. §6.1, the table setting of Ekvall & Kragic
// Table I) as sequences of reaches, gestures and transports of objects on a
// table, with the ground truth the task model should recover. Seeded.
//
// Frames: scripts are written in the table frame of api/task_model.hpp
// (origin at the table-top centre, +x to the demonstrator's right, +y away
// from them, +z up); the glove streams are in the tracker's world frame, in
// which the table-top centre is at kTableCentreInWorld.

#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "pbd/api/hand.hpp"
#include "pbd/api/object_model.hpp"
#include "pbd/api/task_model.hpp"
#include "pbd/sim/devices/glove.hpp"

namespace pbd::sim {

/// Table-top centre in the glove tracker's world frame, m.
inline const Eigen::Vector3d kTableCentreInWorld{0.0, 0.4, 0.0};
/// The world-to-table transform for learning::RoughModelOptions::world_to_table.
[[nodiscard]] Eigen::Isometry3d world_to_table();

/// Height of the hand's sensor above an object's base when holding it, m.
inline constexpr double kGripHeight = 0.06;

/// An object of a scripted scene.
struct ScriptObject {
  std::string label;
  Eigen::Vector3d position;    ///< base centre at the start, table frame, m
  Eigen::Vector3d dimensions;  ///< bounding box, m
  int hue_bin = 0;             ///< dominant hue bin (of api::kHueBins) of its colour
};

/// One gesture of a script: the hand goes to the object (grasps, pour) or to
/// `place` (release) and performs `gesture`.
struct ScriptStep {
  api::Hand hand = api::Hand::kRight;
  api::Gesture gesture = api::Gesture::kPowerGrasp;
  int object = -1;  ///< index into objects: what the gesture takes or releases
  Eigen::Vector3d place =
      Eigen::Vector3d::Zero();  ///< release: where the object's base goes, table frame
};

/// What the abstraction of a demonstration should say, step by step.
struct ExpectedStep {
  api::StepKind kind = api::StepKind::kMove;
  std::string object;  ///< label
  api::RelationKind relation = api::RelationKind::kCentre;
  std::string reference;                   ///< label; empty for kCentre
  std::optional<api::ActionSymbol> grasp;  ///< power or precision grasp of a move
};

/// A task to demonstrate.
struct TaskScript {
  std::string name;
  std::vector<ScriptObject> objects;
  std::vector<ScriptStep> steps;
  std::vector<ExpectedStep> expected;  ///< the abstraction's truth
};

/// The table setting of Ekvall & Kragic Table I: plate to the centre (the
/// reference), then cup, rice, orange and soda each behind, in front of,
/// left of or right of the plate (drawn at random), from random start
/// places at the table's front edge, with the grasps of Table I (cup
/// precision, the others power). With `sides`, cup, rice, orange and soda go
/// to those sides (one task demonstrated several times); start places and
/// distances are still drawn.
TaskScript table_setting_script(
    std::mt19937_64& rng,
    const std::optional<std::array<api::RelationKind, 4>>& sides = std::nullopt);

/// The pour of Ogawara et al. §6.1: the left hand takes the container (a
/// cup) and holds it, the right hand takes the bottle and pours it into the
/// cup, puts the bottle down, and the left hand puts the cup down.
TaskScript pour_script(std::mt19937_64& rng);

/// `script` done `times` times in a row (times >= 1): its steps and expected
/// steps repeated, each object taken from where the repetition before put
/// it down (perform() follows the objects). For long demonstrations, e.g.
/// the end-to-end benchmark's 60 s of two-hand work. Throws api::InputError
/// on "times" below 1.
[[nodiscard]] TaskScript repeated(const TaskScript& script, int times);

/// How many of the script's expected steps `model`'s abstraction has right:
/// each expected step is paired with the first unpaired step of the model
/// of the same kind and object label, and counts when that step's relation,
/// reference label and grasp symbol are the expected ones too. (Extra steps
/// of the model are counted by the caller from the sizes.)
[[nodiscard]] int steps_as_expected(const api::TaskModel& model, const TaskScript& script);

/// Where an object is over a demonstration: at rest from `from_s`, at
/// `position` (table frame), or held by a hand (position nullopt).
struct ObjectState {
  double from_s = 0;
  std::optional<Eigen::Vector3d> position;
};

/// A performed script: both gloves' streams and the objects' truth.
struct TaskRecording {
  GloveRecording glove;
  TaskScript script;
  std::vector<std::vector<ObjectState>> objects;  ///< per script object, in time order

  /// The object resting nearest to `position` (table frame, horizontal
  /// distance) within `radius_m` at time `stamp_s`, as a camera would see
  /// it: label, dimensions, a hue histogram peaked at its hue bin. nullopt
  /// if none.
  [[nodiscard]] std::optional<api::ObjectModel> seen_at(double stamp_s,
                                                        const Eigen::Vector3d& position,
                                                        double radius_m = 0.1) const;
};

/// Performs `script` with the glove simulator's planner: for each step the
/// hand reaches (or transports what it holds) to the object or the place,
/// then does the gesture; the other hand waits (holding what it holds).
TaskRecording perform(GloveSimulator& simulator, const GloveSubject& subject,
                      const TaskScript& script);

}  // namespace pbd::sim
