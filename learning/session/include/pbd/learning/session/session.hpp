#pragma once

// Learning from a live recording: the core of pbd-learning, without DDS.
// Glove samples of both hands stream in; each hand's spotter decides its
// gestures online (Ogawara et al. §3.1 I, the cheap rough analysis on the
// whole stream); for every gesture that takes an object an attention point
// is set as soon as the gesture is decided, so that the detailed analysis
// (perception) can look at the frames it still keeps from just before the
// grasp. With a fingertip-tracker stream and a grasp recogniser, each such
// gesture's robot grasp is recognised from the fingertips (Ekvall & Kragic
// §IV.A, eq. 5-6) as soon as the tracker stream has passed the gesture's
// end. When the stream ends the rough model is built from every gesture,
// the recognised grasps and the object models that came back are attached,
// and the task is abstracted (§3.2, Ekvall & Kragic §IV.C).

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pbd/api/hand.hpp"
#include "pbd/api/object_model.hpp"
#include "pbd/api/task_model.hpp"
#include "pbd/learning/gestures/glove_features.hpp"
#include "pbd/learning/gestures/spotter.hpp"
#include "pbd/learning/grasps/grasp.hpp"
#include "pbd/learning/tasks/abstraction.hpp"
#include "pbd/learning/tasks/rough_model.hpp"

namespace pbd::learning {

/// Settings of a session.
struct SessionOptions {
  /// world_to_table from the recording's manifest; grasp lead and hand-over slack.
  RoughModelOptions rough;
  /// Frames between a gesture's end and its decision (StreamingSpotter).
  int latency_frames = 30;
  AbstractionOptions abstraction;
  /// An object seen again where one of the same label was released keeps its id, m.
  double same_place_m = 0.06;
  /// The hand size the grasp recogniser needs (open_hand_size()) comes from
  /// the first this-many seconds of each hand's tracker stream: a
  /// demonstration starts with the hand open (Ekvall & Kragic: "the user is
  /// assumed to start with the hand opened"), and the bundle format has no
  /// separate calibration recording. The window ends earlier when the hand's
  /// first gesture starts sooner than rough.grasp_lead_s after it (the hand
  /// may already be reaching and preshaping then), s.
  double hand_calibration_s = 1.0;
};

/// The grasp recognised for one gesture that takes an object.
struct GraspOutcome {
  std::size_t gesture = 0;            ///< index into SessionLearner::gestures()
  std::optional<GraspResult> result;  ///< nullopt: not recognised (see note)
  std::string note;                   ///< why not recognised; empty when recognised
};

/// A request for the detailed analysis at an attention point.
struct AttentionRequest {
  int index = 0;  ///< per session, from 0, in the order the gestures were decided
  /// kind kBeforeGrasp; action_index is -1 (the action's index is known
  /// only when the model is built). Stamp: device time, s; position: table frame, m.
  api::AttentionPoint ap;
};

/// Counts of a session, for progress and reports.
struct SessionCounts {
  std::array<std::uint64_t, 2> samples{};          ///< glove samples taken, [left, right]
  std::array<std::uint64_t, 2> rejected{};         ///< glove samples the feature extractor refused
  std::array<std::uint64_t, 2> tracker_samples{};  ///< tracker samples taken, [left, right]
  std::array<std::uint64_t, 2>
      tracker_rejected{};               ///< of those, refused (non-finite, stamp not increasing)
  std::size_t grasps_recognised = 0;    ///< gestures with a recognised robot grasp
  std::size_t grasps_unrecognised = 0;  ///< gestures whose grasp could not be recognised
  std::size_t gestures = 0;             ///< gestures decided so far
  std::size_t attention_points = 0;     ///< analysis requests made
  std::size_t answered = 0;             ///< of those, answered (with or without an object)
  std::size_t recognised = 0;           ///< of those answered, with an object model
};

/// One recording of both hands. Not thread-safe; one per session.
class SessionLearner {
 public:
  /// `network` and `grasps` must outlive the learner. Without `grasps`
  /// (nullptr) tracker samples are counted and dropped and no action gets a
  /// robot grasp.
  SessionLearner(const GestureNetwork& network, SessionOptions options,
                 const GraspRecognizer* grasps = nullptr);

  /// Feeds one glove sample of `hand` (stamps increasing per hand, device
  /// time, s; positions in the tracker's world frame). Appends the analysis
  /// requests of gestures decided now to `out`. A bad sample (non-finite,
  /// stamp not after the previous) is counted in rejected and skipped.
  /// Throws std::logic_error after finish().
  void push(api::Hand hand, const api::GloveSample& sample, std::vector<AttentionRequest>& out);

  /// Feeds one fingertip-tracker sample of `hand` (device time, s, on the
  /// glove's clock; world frame). A sample with a non-finite value or a
  /// stamp not after the previous one is counted in tracker_rejected and
  /// skipped. Recognises the grasps of decided gestures whose end this
  /// hand's stream has now passed. Throws std::logic_error after finish().
  void push_tracker(api::Hand hand, const api::TrackerSample& sample);

  /// The stream ended: decides what is left and appends its requests.
  void finish(std::vector<AttentionRequest>& out);
  [[nodiscard]] bool finished() const noexcept { return finished_; }

  /// The detailed analysis' answer for request `index`: the object model, or
  /// nullopt when nothing was recognised there. Throws api::InputError on
  /// "index" for an index never requested; a second answer replaces the first.
  void set_object(int index, std::optional<api::ObjectModel> object);

  /// The grasps recognised so far (with a recogniser), in gesture decision
  /// order; finish() recognises the rest from what the tracker streams have.
  [[nodiscard]] const std::vector<GraspOutcome>& grasps() const noexcept { return grasp_outcomes_; }

  /// Request indices not answered yet.
  [[nodiscard]] std::vector<int> unanswered() const;

  /// The task model: rough model of every gesture, each action's
  /// robot_grasp from its recognised grasp (unset where none was: no tracker
  /// stream, no recogniser, or too few posture changes; the planner then
  /// uses the precision grasp for a precision-grasp action and the wrap
  /// otherwise), the answered object models attached, abstracted. `report`, if given, says what the
  /// attachment did. Callable before finish() (then a model of the gestures
  /// decided so far).
  [[nodiscard]] api::TaskModel build(const std::string& id, const api::Provenance& provenance,
                                     AttachReport* report = nullptr) const;

  /// Gestures decided so far, both hands, in decision order.
  [[nodiscard]] const std::vector<SpottedGesture>& gestures() const noexcept { return gestures_; }
  /// The requests made so far, by index.
  [[nodiscard]] const std::vector<AttentionRequest>& requests() const noexcept { return requests_; }
  [[nodiscard]] SessionCounts counts() const;

 private:
  void take_new_gestures(std::size_t from, std::vector<AttentionRequest>& out);
  // Recognises the pending grasps whose hand's tracker stream reached their end (all of them with
  // `all`).
  void recognise_grasps(bool all);
  GraspOutcome recognise(std::size_t gesture);

  const GestureNetwork& network_;
  SessionOptions options_;
  std::array<GloveFeatureExtractor, 2> features_;
  std::array<StreamingSpotter, 2> spotters_;
  std::array<std::vector<api::GloveSample>, 2> samples_;
  std::array<std::uint64_t, 2> taken_{};
  std::vector<SpottedGesture> gestures_;
  std::vector<AttentionRequest> requests_;
  std::map<int, std::optional<api::ObjectModel>> answers_;
  const GraspRecognizer* grasps_;
  std::array<std::vector<api::TrackerSample>, 2> tracker_;
  std::array<std::uint64_t, 2> tracker_taken_{};
  std::array<std::uint64_t, 2> tracker_rejected_{};
  std::array<std::optional<double>, 2> hand_size_m_;  // from the calibration window, once known
  std::vector<std::size_t> pending_grasps_;  // gesture indices waiting for the tracker stream
  std::vector<GraspOutcome> grasp_outcomes_;
  GloveFeature feature_;
  bool finished_ = false;
};

}  // namespace pbd::learning
