#pragma once

// The rough task model and its attention points (Ogawara et al. §3.1 I and
// §3.2): from the gestures the spotter found in the glove stream, the hand
// actions of both hands with times and positions; attention points at the
// segment boundaries, just before each grasp so that the object is not yet
// hidden by the hand; and the interface through which the detailed analysis
// (perception, on the stereo frames it kept around each AP) attaches object
// models to the actions. The rough analysis is cheap and runs on the whole
// stream; the detailed one runs only at the APs.

#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "pbd/api/hand.hpp"
#include "pbd/api/task_model.hpp"
#include "pbd/learning/gestures/spotter.hpp"

namespace pbd::learning {

/// True for the action symbols whose gesture starts by closing the hand on
/// an object: power and precision grasp, pour (cls roll) and hand-over
/// (prc forw) (Table 2). An AP is set just before each of them.
[[nodiscard]] bool takes_object(api::ActionSymbol s) noexcept;

/// Settings of the rough model.
struct RoughModelOptions {
  /// Pose of the tracker's world frame in the table frame (see
  /// api/task_model.hpp): p_table = world_to_table * p_world.
  Eigen::Isometry3d world_to_table = Eigen::Isometry3d::Identity();
  /// How long before a grasp starts its AP is set, s: the hand is near the
  /// object but does not yet cover it. In the simulated demonstrations the
  /// reach ends about a second before the fingers start to close, with the
  /// hand hovering over the object meanwhile: 0.3 s (the first choice)
  /// showed perception a covered object, 1.5 s shows it with the hand still
  /// approaching. The object stays where it is until the grasp, so an early
  /// AP costs nothing but the risk of an object placed just before.
  double grasp_lead_s = 1.5;
  /// A hand-over gesture and the other hand's precision grasp count as one
  /// two-hand hand-over when they overlap within this slack, s.
  double hand_over_slack_s = 1.0;
  /// A pour turns the wrist about the forearm axis (Table 2's roll); a
  /// spotted pour whose hand turned less than this between its start and
  /// end is a power grasp followed by a held transport, which the spotter's
  /// roll primitive also fits, rad. 0 turns the check off.
  double min_pour_turn_rad = 0.5;
};

/// Largest turn of the hand about its forearm axis (the sensor's y, see
/// api::GloveSample) between `start_s` and `end_s`, relative to its
/// orientation at `start_s`, rad (>= 0). 0 when no sample lies in the span.
[[nodiscard]] double forearm_turn(const std::vector<api::GloveSample>& stream, double start_s,
                                  double end_s);

/// Builds the rough task model of one demonstration: one HandAction per
/// spotted gesture (the OK sign is left out: it only trains the spotter; a
/// pour that turned the wrist less than options.min_pour_turn_rad is a
/// power grasp),
/// ordered by start time, with the Table 1 default priorities. Position: the
/// hand at the end of the gesture (where it closed, opened or poured), in the
/// table frame. A hand-over whose taker's precision grasp was spotted has hand
/// kBoth. Attention points: kBeforeGrasp `grasp_lead_s` before every action
/// that takes an object (takes_object()), at the position the hand closes
/// on it; kSegmentStart at the start of the others; kSegmentEnd at the end of
/// every action. `samples` are both hands' glove streams [left, right]
/// (positions in the world frame); a gesture of a hand with no samples is
/// an api::InputError on "samples". The model has no objects yet.
api::TaskModel build_rough_model(const std::vector<SpottedGesture>& gestures,
                                 const std::array<std::vector<api::GloveSample>, 2>& samples,
                                 const std::string& id, const api::Provenance& provenance,
                                 const RoughModelOptions& options = {});

/// The kBeforeGrasp attention point build_rough_model() sets for gesture
/// `g` (action_index -1: the action's index is known only once every
/// gesture is in), computed from the glove stream of g's hand (world frame)
/// up to g's end; nullopt for a gesture that takes no object. What the
/// online learner (session.hpp) asks the detailed analysis for while the
/// frames are still in perception's buffer. Throws api::InputError for an
/// empty stream.
[[nodiscard]] std::optional<api::AttentionPoint> before_grasp_attention(
    const SpottedGesture& g, const std::vector<api::GloveSample>& stream,
    const RoughModelOptions& options = {});
/// Hand position at `stamp_s` by linear interpolation of a glove stream
/// (clamped at its ends), world frame, m. Throws api::InputError for an
/// empty stream.
[[nodiscard]] Eigen::Vector3d hand_position_at(const std::vector<api::GloveSample>& samples,
                                               double stamp_s);

/// The hand that performed each action of `model`: its own hand, and for a
/// two-hand (kBoth) action the hand of its attention points (the giver of a
/// hand-over); kRight when a kBoth action has no AP.
[[nodiscard]] std::vector<api::Hand> acting_hands(const api::TaskModel& model);

/// The detailed analysis at an attention point (perception, issue 5; a
/// simulator in the evaluation). Called only at kBeforeGrasp APs.
class DetailedAnalysis {
 public:
  DetailedAnalysis() = default;
  virtual ~DetailedAnalysis() = default;
  DetailedAnalysis(const DetailedAnalysis&) = delete;
  DetailedAnalysis& operator=(const DetailedAnalysis&) = delete;
  DetailedAnalysis(DetailedAnalysis&&) = delete;
  DetailedAnalysis& operator=(DetailedAnalysis&&) = delete;
  /// The model of the object the hand is about to take at `ap`, or nullopt
  /// when nothing was recognised there. Its id is ignored (the task model
  /// assigns ids).
  virtual std::optional<api::ObjectModel> analyse(const api::AttentionPoint& ap) = 0;
};

/// What attach_object_models() did.
struct AttachReport {
  int analysed = 0;    ///< APs handed to the analysis
  int recognised = 0;  ///< of those, with an object model
  int propagated = 0;  ///< actions that got their object from an earlier grasp
};

/// Runs `analysis` at every kBeforeGrasp AP of `model` and attaches the
/// results (attach_object_model), then follows each object while its hand
/// holds it: the hand's later actions up to and including its release act
/// on it; a hand-over passes it to the taker's precision grasp (which then
/// needs no analysis); a pour's target_object is the object the other hand
/// holds then. An object seen again at the place where an object of the same
/// label was released (within `same_place_m`) keeps that object's id.
AttachReport attach_object_models(api::TaskModel& model, DetailedAnalysis& analysis,
                                  double same_place_m = 0.06);

/// Attaches one object model to action `action_index`: adds it to
/// model.objects with a fresh id ("obj0", "obj1", ...) unless `reuse_id`
/// names an object already there, and sets the action's object_model.
/// Returns the id. Throws api::InputError (field "action_index") for an
/// index out of range.
std::string attach_object_model(api::TaskModel& model, int action_index, api::ObjectModel object,
                                const std::optional<std::string>& reuse_id = std::nullopt);

}  // namespace pbd::learning
