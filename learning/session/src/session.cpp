#include "pbd/learning/session/session.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "pbd/api/error.hpp"

namespace pbd::learning {

namespace {

// The answers of the online requests, found again by hand and stamp: the
// model's kBeforeGrasp APs are computed by the same function from the same
// gesture and stream, so they carry the very stamps that were requested.
class AnsweredAnalysis final : public DetailedAnalysis {
 public:
  AnsweredAnalysis(const std::vector<AttentionRequest>& requests,
                   const std::map<int, std::optional<api::ObjectModel>>& answers)
      : requests_(requests), answers_(answers) {}

  std::optional<api::ObjectModel> analyse(const api::AttentionPoint& ap) override {
    for (const auto& r : requests_) {
      if (r.ap.hand != ap.hand || std::abs(r.ap.stamp_s - ap.stamp_s) > 1e-9) continue;
      const auto it = answers_.find(r.index);
      if (it != answers_.end()) return it->second;
    }
    return std::nullopt;
  }

 private:
  const std::vector<AttentionRequest>& requests_;
  const std::map<int, std::optional<api::ObjectModel>>& answers_;
};

}  // namespace

SessionLearner::SessionLearner(const GestureNetwork& network, SessionOptions options,
                               const GraspRecognizer* grasps)
    : network_(network),
      options_(options),
      features_{GloveFeatureExtractor(api::Hand::kLeft), GloveFeatureExtractor(api::Hand::kRight)},
      spotters_{StreamingSpotter(network, api::Hand::kLeft, options.latency_frames),
                StreamingSpotter(network, api::Hand::kRight, options.latency_frames)},
      grasps_(grasps) {
  // A 60 s demonstration at 30 Hz per hand, so that the stream rarely reallocates.
  for (auto& s : samples_) s.reserve(2048);
  if (grasps_ != nullptr) {
    for (auto& s : tracker_) s.reserve(2048);
  }
}

void SessionLearner::push_tracker(api::Hand hand, const api::TrackerSample& sample) {
  if (finished_) throw std::logic_error("SessionLearner::push_tracker after finish");
  const auto h = static_cast<std::size_t>(hand);
  ++tracker_taken_[h];
  auto& stream = tracker_[h];
  bool finite = std::isfinite(sample.stamp_s) && sample.reference_position.allFinite() &&
                sample.reference_euler.allFinite();
  for (const auto& tip : sample.tips) finite = finite && tip.allFinite();
  if (!finite || (!stream.empty() && !(sample.stamp_s > stream.back().stamp_s))) {
    ++tracker_rejected_[h];
    return;
  }
  if (grasps_ == nullptr) return;
  stream.push_back(sample);
  recognise_grasps(false);
}

void SessionLearner::recognise_grasps(bool all) {
  std::size_t kept = 0;
  for (const std::size_t i : pending_grasps_) {
    const auto& g = gestures_[i];
    const auto& stream = tracker_[static_cast<std::size_t>(g.hand)];
    if (!all && (stream.empty() || stream.back().stamp_s < g.end_s)) {
      pending_grasps_[kept++] = i;
      continue;
    }
    grasp_outcomes_.push_back(recognise(i));
  }
  pending_grasps_.resize(kept);
}

GraspOutcome SessionLearner::recognise(std::size_t gesture) {
  const auto& g = gestures_[gesture];
  const auto h = static_cast<std::size_t>(g.hand);
  const auto& stream = tracker_[h];
  GraspOutcome out{gesture, std::nullopt, {}};
  if (stream.empty()) {
    out.note = "no tracker samples of the " + std::string(api::to_string(g.hand)) + " hand";
    return out;
  }
  if (!hand_size_m_[h]) {
    // The calibration window: the open hand before it starts to reach for
    // its first gesture (gestures of a hand are decided in time order).
    double until = stream.front().stamp_s + options_.hand_calibration_s;
    for (const auto& other : gestures_) {
      if (other.hand == g.hand) {
        until = std::min(until, other.start_s - options_.rough.grasp_lead_s);
        break;
      }
    }
    std::vector<api::TrackerSample> open;
    for (const auto& s : stream) {
      if (s.stamp_s >= until) break;
      open.push_back(s);
    }
    if (open.empty()) {
      out.note = "no open-hand calibration: the " + std::string(api::to_string(g.hand)) +
                 " hand's first gesture starts within " +
                 std::to_string(options_.rough.grasp_lead_s) + " s of its tracker stream";
      return out;
    }
    hand_size_m_[h] = open_hand_size(open);
  }
  // The grasp's history: since the hand's previous gesture ended (it opened
  // then), up to this gesture's end, where the object moves; eq. 5-6 find
  // the grasp in it.
  double from = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < gesture; ++k) {
    if (gestures_[k].hand == g.hand && gestures_[k].end_s <= g.start_s)
      from = std::max(from, gestures_[k].end_s);
  }
  std::vector<api::TrackerSample> history;
  for (const auto& s : stream) {
    if (s.stamp_s > g.end_s) break;
    if (s.stamp_s > from) history.push_back(s);
  }
  auto r = grasps_->segment_and_classify(history, *hand_size_m_[h]);
  if (r) {
    out.result = r.value();
  } else {
    out.note = r.error();
  }
  return out;
}

void SessionLearner::push(api::Hand hand, const api::GloveSample& sample,
                          std::vector<AttentionRequest>& out) {
  if (finished_) throw std::logic_error("SessionLearner::push after finish");
  const auto h = static_cast<std::size_t>(hand);
  ++taken_[h];
  const FeatureStatus status = features_[h].push(sample, feature_);
  if (status == FeatureStatus::kRejected) return;
  samples_[h].push_back(sample);
  if (status != FeatureStatus::kFeature) return;  // warm-up: no velocity yet
  const std::size_t before = gestures_.size();
  spotters_[h].push(feature_, sample.stamp_s, gestures_);
  take_new_gestures(before, out);
}

void SessionLearner::finish(std::vector<AttentionRequest>& out) {
  if (finished_) return;
  finished_ = true;
  const std::size_t before = gestures_.size();
  for (auto& s : spotters_) s.finish(gestures_);
  take_new_gestures(before, out);
  recognise_grasps(true);
}

void SessionLearner::take_new_gestures(std::size_t from, std::vector<AttentionRequest>& out) {
  for (std::size_t i = from; i < gestures_.size(); ++i) {
    const auto& g = gestures_[i];
    auto ap = before_grasp_attention(g, samples_[static_cast<std::size_t>(g.hand)], options_.rough);
    if (!ap) continue;
    if (grasps_ != nullptr) pending_grasps_.push_back(i);
    AttentionRequest r{static_cast<int>(requests_.size()), *ap};
    requests_.push_back(r);
    out.push_back(r);
  }
}

void SessionLearner::set_object(int index, std::optional<api::ObjectModel> object) {
  if (index < 0 || index >= static_cast<int>(requests_.size())) {
    throw api::InputError(
        "index", std::to_string(index),
        "no such attention point (" + std::to_string(requests_.size()) + " requested)");
  }
  answers_[index] = std::move(object);
}

std::vector<int> SessionLearner::unanswered() const {
  std::vector<int> out;
  for (const auto& r : requests_) {
    if (answers_.find(r.index) == answers_.end()) out.push_back(r.index);
  }
  return out;
}

api::TaskModel SessionLearner::build(const std::string& id, const api::Provenance& provenance,
                                     AttachReport* report) const {
  api::TaskModel m = build_rough_model(gestures_, samples_, id, provenance, options_.rough);
  // Each recognised grasp to its action: the one of the same hand starting
  // at the gesture's start (build_rough_model keeps the gesture's stamps).
  const auto hands = acting_hands(m);
  for (const auto& o : grasp_outcomes_) {
    if (!o.result) continue;
    const auto& g = gestures_[o.gesture];
    for (std::size_t i = 0; i < m.actions.size(); ++i) {
      auto& a = m.actions[i];
      if (hands[i] != g.hand || a.time_stamp.value.start_s != g.start_s) continue;
      a.robot_grasp = o.result->robot;
      a.human_grasp = o.result->human;
    }
  }
  AnsweredAnalysis analysis(requests_, answers_);
  const AttachReport r = attach_object_models(m, analysis, options_.same_place_m);
  if (report != nullptr) *report = r;
  abstract_task(m, options_.abstraction);
  return m;
}

SessionCounts SessionLearner::counts() const {
  SessionCounts c;
  for (std::size_t h = 0; h < 2; ++h) {
    c.samples[h] = taken_[h];
    c.rejected[h] = features_[h].rejected();
  }
  c.tracker_samples = tracker_taken_;
  c.tracker_rejected = tracker_rejected_;
  for (const auto& o : grasp_outcomes_)
    (o.result ? c.grasps_recognised : c.grasps_unrecognised) += 1;
  c.gestures = gestures_.size();
  c.attention_points = requests_.size();
  c.answered = answers_.size();
  for (const auto& [index, object] : answers_) c.recognised += object.has_value() ? 1 : 0;
  return c;
}

}  // namespace pbd::learning
