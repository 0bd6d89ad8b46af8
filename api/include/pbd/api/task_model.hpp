#pragma once

// Task models (what-to-do): the hand actions of Ogawara et al. Table 1 with
// their priorities, the attention points of §3.1, and the abstraction of
// Ekvall & Kragic §VI.A (a reference object, later placements relative to
// it). JSON codecs in pbd/api/model_json.hpp; schema in
// api/schemas/task_model.schema.json; design in docs/ARCHITECTURE.md.
//
// The table frame: origin at the centre of the table top, +x to the
// demonstrator's right, +y away from the demonstrator (so "behind" is +y as
// the demonstrator sees it), +z up; metres.

#include <Eigen/Core>
#include <array>
#include <chrono>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pbd/api/behaviour_model.hpp"
#include "pbd/api/hand.hpp"
#include "pbd/api/object_model.hpp"

namespace pbd::api {

/// Action symbols of Ogawara et al. Table 1: the gestures of Table 2 less
/// the OK sign, which only trains the spotter.
enum class ActionSymbol {
  kPowerGrasp = 0,
  kPrecisionGrasp = 1,
  kRelease = 2,
  kPour = 3,
  kHandOver = 4
};
inline constexpr int kActionSymbolCount = 5;
/// "power_grasp", "precision_grasp", "release", "pour", "hand_over" (as the gestures).
[[nodiscard]] std::string_view to_string(ActionSymbol s) noexcept;
/// Parses a name written by to_string; nullopt for any other text.
[[nodiscard]] std::optional<ActionSymbol> action_symbol_from_string(std::string_view s) noexcept;
/// The action symbol of a spotted gesture; nullopt for the OK sign.
[[nodiscard]] std::optional<ActionSymbol> action_symbol_for(Gesture g) noexcept;
/// True for the power and the precision grasp.
[[nodiscard]] bool is_grasp(ActionSymbol s) noexcept;

/// Which hand performs an action (Table 1: Right, Left, Both).
enum class ActionHand { kLeft = 0, kRight = 1, kBoth = 2 };
/// "left", "right", "both".
[[nodiscard]] std::string_view to_string(ActionHand h) noexcept;
[[nodiscard]] std::optional<ActionHand> action_hand_from_string(std::string_view s) noexcept;
/// The ActionHand of one hand.
[[nodiscard]] ActionHand action_hand(Hand h) noexcept;
/// True when an action performed by `a` involves hand `h`.
[[nodiscard]] bool involves(ActionHand a, Hand h) noexcept;

/// The attributes of a hand action (Table 1).
enum class AttributeKind {
  kTimeStamp = 0,
  kActionSymbol = 1,
  kHand = 2,
  kPosition = 3,
  kObjectModel = 4
};
inline constexpr int kAttributeKindCount = 5;
/// "time_stamp", "action_symbol", "hand", "position", "object_model": also the JSON keys.
[[nodiscard]] std::string_view to_string(AttributeKind k) noexcept;

/// Priorities run from kMinPriority (may be dropped first) to kMaxPriority;
/// Table 1 uses 1 (low) to 3 (high). Overrides may use the whole range.
inline constexpr int kMinPriority = 0;
inline constexpr int kMaxPriority = 9;
/// Table 1: time stamp 1, action symbol 3, hand 2, position 1, object model 3.
[[nodiscard]] constexpr int default_priority(AttributeKind k) noexcept {
  constexpr std::array<int, kAttributeKindCount> kTable1 = {1, 3, 2, 1, 3};
  return kTable1[static_cast<std::size_t>(k)];
}

/// An attribute value with its priority (Ogawara et al. §3.2 "Priority": at
/// execution, attributes of lower priority are dropped first when the exact
/// plan fails).
template <class T>
struct Attribute {
  T value{};
  int priority = 1;
};

/// Demonstration time span of an action, s (same clock as the glove stream).
struct TimeSpan {
  double start_s = 0;  ///< first frame of the gesture
  double stop_s = 0;   ///< frame its end posture was reached; >= start_s
};

/// How much an action varied over several demonstrations of one task
/// (Ogawara et al. §3.1 II); present on the actions of a merged task model.
struct ActionSpread {
  int support = 1;         ///< demonstrations the action was seen in (>= 2 after a merge)
  int demonstrations = 1;  ///< demonstrations merged
  double start_sd_s = 0;   ///< standard deviation of the start time relative to the first action, s
  double duration_sd_s = 0;                                 ///< of the duration, s
  Eigen::Vector3d position_sd_m = Eigen::Vector3d::Zero();  ///< of the position per axis, m
  double hand_agreement = 1;    ///< fraction of supporting demonstrations with the model's hand
  double object_agreement = 1;  ///< fraction with the model's object label (1 when no objects)
};

/// One hand action (Ogawara et al. Table 1 and Fig. 2). Every attribute has
/// its own priority, initialised from Table 1 and overridable.
struct HandAction {
  Attribute<TimeSpan> time_stamp{{}, default_priority(AttributeKind::kTimeStamp)};
  Attribute<ActionSymbol> action_symbol{ActionSymbol::kPowerGrasp,
                                        default_priority(AttributeKind::kActionSymbol)};
  Attribute<ActionHand> hand{ActionHand::kRight, default_priority(AttributeKind::kHand)};
  /// Where the hand was at the action (the grasp point for a grasp, the
  /// placement for a release), table frame, m.
  Attribute<Eigen::Vector3d> position{Eigen::Vector3d::Zero(),
                                      default_priority(AttributeKind::kPosition)};
  /// ObjectModel::id of the manipulated object in TaskModel::objects;
  /// nullopt until the detailed analysis at the action's AP attached one.
  Attribute<std::optional<std::string>> object_model{std::nullopt,
                                                     default_priority(AttributeKind::kObjectModel)};

  /// Robot grasp (Ekvall & Kragic) for a grasp action, when recognised.
  std::optional<RobotGrasp> robot_grasp;
  /// Human grasp of Cutkosky's taxonomy, when recognised.
  std::optional<HumanGrasp> human_grasp;
  /// ObjectModel::id of the object acted on: the container poured into for a
  /// pour; empty otherwise.
  std::optional<std::string> target_object;
  /// Variation over demonstrations; present on merged models only.
  std::optional<ActionSpread> spread;

  /// Priority of one attribute.
  [[nodiscard]] int priority(AttributeKind k) const noexcept;
  /// Overrides the priority of one attribute. Throws InputError (field
  /// "priority") outside [kMinPriority, kMaxPriority].
  void set_priority(AttributeKind k, int priority);
  /// The attributes from lowest to highest priority; ties in the order
  /// time stamp, position, hand, object model, action symbol (so with the
  /// Table 1 defaults a planner drops Position before Hand, as in §3.2).
  [[nodiscard]] std::array<AttributeKind, kAttributeKindCount> drop_order() const noexcept;
};

/// Why an attention point was set.
enum class AttentionKind {
  kBeforeGrasp = 0,   ///< just before a grasp: the object is not yet hidden by the hand
  kSegmentStart = 1,  ///< start of a non-grasp action
  kSegmentEnd = 2,    ///< end of an action
};
/// "before_grasp", "segment_start", "segment_end".
[[nodiscard]] std::string_view to_string(AttentionKind k) noexcept;
[[nodiscard]] std::optional<AttentionKind> attention_kind_from_string(std::string_view s) noexcept;

/// An attention point (Ogawara et al. §3.1 I): where and when the detailed
/// analysis (stereo images) should look.
struct AttentionPoint {
  AttentionKind kind = AttentionKind::kBeforeGrasp;
  double stamp_s = 0;  ///< demonstration time to look at, s
  Eigen::Vector3d position =
      Eigen::Vector3d::Zero();  ///< where to look: the hand then, table frame, m
  Hand hand = Hand::kRight;     ///< hand whose action set it
  int action_index = 0;         ///< index into TaskModel::actions
};

/// Placement relations of the abstraction (Ekvall & Kragic §VI.A, Table I,
/// extended by on and into). kCentre is the reference object's own placement.
enum class RelationKind {
  kCentre = 0,
  kBehind = 1,
  kInFrontOf = 2,
  kLeftOf = 3,
  kRightOf = 4,
  kOn = 5,
  kInto = 6
};
inline constexpr int kRelationKindCount = 7;
/// "centre", "behind", "in_front_of", "left_of", "right_of", "on", "into".
[[nodiscard]] std::string_view to_string(RelationKind k) noexcept;
[[nodiscard]] std::optional<RelationKind> relation_kind_from_string(std::string_view s) noexcept;

/// Where a step left its object, relative to the reference object.
struct Relation {
  RelationKind kind = RelationKind::kCentre;
  /// ObjectModel::id of the reference; nullopt for kCentre.
  std::optional<std::string> reference;
  /// Placement minus the reference's placement (kCentre: minus the table
  /// centre), table frame, m.
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();
  /// Horizontal distance |offset_m.xy|, m.
  double distance_m = 0;
};

/// Kinds of abstract steps.
enum class StepKind { kMove = 0, kPour = 1, kHandOver = 2 };
/// "move", "pour", "hand_over".
[[nodiscard]] std::string_view to_string(StepKind k) noexcept;
[[nodiscard]] std::optional<StepKind> step_kind_from_string(std::string_view s) noexcept;

/// One abstract step: "Move cup with precision grasp, behind plate".
struct TaskStep {
  StepKind kind = StepKind::kMove;
  /// ObjectModel::id of the object moved (or poured from); empty when no
  /// object model was attached.
  std::string object;
  std::optional<RobotGrasp> grasp;           ///< grasp the object was taken with
  std::optional<ActionSymbol> grasp_symbol;  ///< power or precision grasp, from the glove
  Relation relation;
  std::vector<int> actions;  ///< indices into TaskModel::actions that make up the step
};

/// Who, when and with what a model was made.
struct Provenance {
  std::string demonstration_id;  ///< id of the demonstration recording; non-empty
  std::chrono::system_clock::time_point recorded_at{};  ///< when it was demonstrated (UTC)
  std::string subject;                                  ///< who demonstrated (an id, not a name)
  std::string software_version;  ///< pbd version that built the model, "major.minor.patch"
};

/// Version of the task-model JSON schema this code writes. Readers accept
/// this version and older ones (migrated on read).
inline constexpr int kTaskModelSchemaVersion = 1;

/// A task model: the ordered hand actions of a demonstration with the
/// object models found at their attention points, the abstraction into
/// steps, and (later) the behaviour model.
struct TaskModel {
  int schema_version = kTaskModelSchemaVersion;
  /// Stable identifier across versions; 1-128 characters of [A-Za-z0-9._:-].
  std::string id;
  /// Version assigned by the model store on put (1, 2, ...); 0 = not stored.
  int version = 0;
  std::string name;  ///< task name, e.g. "pour", "table setting"
  Provenance provenance;
  /// For a model merged from several demonstrations: their provenance.
  std::vector<Provenance> merged_from;
  /// Hand actions of both hands, ordered by start time.
  std::vector<HandAction> actions;
  /// Object models referred to by the actions, the steps and the behaviour.
  std::vector<ObjectModel> objects;
  std::vector<AttentionPoint> attention_points;
  /// ObjectModel::id of the reference object (the first moved), when abstracted.
  std::optional<std::string> reference_object;
  /// The abstraction, in order.
  std::vector<TaskStep> steps;
  /// Behaviour level; filled by issue 8.
  std::optional<BehaviourModel> behaviour;

  /// The object model with this id, or nullptr.
  [[nodiscard]] const ObjectModel* find_object(std::string_view object_id) const noexcept;
};

/// ISO 8601 UTC text with milliseconds, "2024-05-01T12:00:00.000Z".
[[nodiscard]] std::string format_utc(std::chrono::system_clock::time_point t);
/// Parses "YYYY-MM-DDTHH:MM:SS[.fff]Z" (or with a +HH:MM / -HH:MM offset).
/// Throws InputError naming `field` for anything else.
[[nodiscard]] std::chrono::system_clock::time_point parse_utc(const std::string& text,
                                                              const std::string& field);

}  // namespace pbd::api
