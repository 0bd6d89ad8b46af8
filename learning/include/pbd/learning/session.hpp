#pragma once

// Learning from a live recording: the core of pbd-learning, without DDS.
// Glove samples of both hands stream in; each hand's spotter decides its
// gestures online (Ogawara et al. §3.1 I, the cheap rough analysis on the
// whole stream); for every gesture that takes an object an attention point
// is set as soon as the gesture is decided, so that the detailed analysis
// (perception) can look at the frames it still keeps from just before the
// grasp. When the stream ends the rough model is built from every gesture,
// the object models that came back are attached at their APs, and the task
// is abstracted (§3.2, Ekvall & Kragic §IV.C).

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
#include "pbd/learning/abstraction.hpp"
#include "pbd/learning/glove_features.hpp"
#include "pbd/learning/rough_model.hpp"
#include "pbd/learning/spotter.hpp"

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
  std::array<std::uint64_t, 2> samples{};   ///< glove samples taken, [left, right]
  std::array<std::uint64_t, 2> rejected{};  ///< glove samples the feature extractor refused
  std::size_t gestures = 0;                 ///< gestures decided so far
  std::size_t attention_points = 0;         ///< analysis requests made
  std::size_t answered = 0;                 ///< of those, answered (with or without an object)
  std::size_t recognised = 0;               ///< of those answered, with an object model
};

/// One recording of both hands. Not thread-safe; one per session.
class SessionLearner {
 public:
  /// `network` must outlive the learner.
  SessionLearner(const GestureNetwork& network, SessionOptions options);

  /// Feeds one glove sample of `hand` (stamps increasing per hand, device
  /// time, s; positions in the tracker's world frame). Appends the analysis
  /// requests of gestures decided now to `out`. A bad sample (non-finite,
  /// stamp not after the previous) is counted in rejected and skipped.
  /// Throws std::logic_error after finish().
  void push(api::Hand hand, const api::GloveSample& sample, std::vector<AttentionRequest>& out);

  /// The stream ended: decides what is left and appends its requests.
  void finish(std::vector<AttentionRequest>& out);
  [[nodiscard]] bool finished() const noexcept { return finished_; }

  /// The detailed analysis' answer for request `index`: the object model, or
  /// nullopt when nothing was recognised there. Throws api::InputError on
  /// "index" for an index never requested; a second answer replaces the first.
  void set_object(int index, std::optional<api::ObjectModel> object);

  /// Request indices not answered yet.
  [[nodiscard]] std::vector<int> unanswered() const;

  /// The task model: rough model of every gesture, the answered object
  /// models attached, abstracted. `report`, if given, says what the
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

  const GestureNetwork& network_;
  SessionOptions options_;
  std::array<GloveFeatureExtractor, 2> features_;
  std::array<StreamingSpotter, 2> spotters_;
  std::array<std::vector<api::GloveSample>, 2> samples_;
  std::array<std::uint64_t, 2> taken_{};
  std::vector<SpottedGesture> gestures_;
  std::vector<AttentionRequest> requests_;
  std::map<int, std::optional<api::ObjectModel>> answers_;
  GloveFeature feature_;
  bool finished_ = false;
};

}  // namespace pbd::learning
