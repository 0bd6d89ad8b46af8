#include "pbd/learning/session.hpp"

#include <cmath>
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

SessionLearner::SessionLearner(const GestureNetwork& network, SessionOptions options)
    : network_(network),
      options_(options),
      features_{GloveFeatureExtractor(api::Hand::kLeft), GloveFeatureExtractor(api::Hand::kRight)},
      spotters_{StreamingSpotter(network, api::Hand::kLeft, options.latency_frames),
                StreamingSpotter(network, api::Hand::kRight, options.latency_frames)} {
  // A 60 s demonstration at 30 Hz per hand, so that the stream rarely reallocates.
  for (auto& s : samples_) s.reserve(2048);
}

void SessionLearner::push(api::Hand hand, const api::GloveSample& sample, std::vector<AttentionRequest>& out) {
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
}

void SessionLearner::take_new_gestures(std::size_t from, std::vector<AttentionRequest>& out) {
  for (std::size_t i = from; i < gestures_.size(); ++i) {
    const auto& g = gestures_[i];
    auto ap = before_grasp_attention(g, samples_[static_cast<std::size_t>(g.hand)], options_.rough);
    if (!ap) continue;
    AttentionRequest r{static_cast<int>(requests_.size()), *ap};
    requests_.push_back(r);
    out.push_back(r);
  }
}

void SessionLearner::set_object(int index, std::optional<api::ObjectModel> object) {
  if (index < 0 || index >= static_cast<int>(requests_.size())) {
    throw api::InputError("index", std::to_string(index),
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
  c.gestures = gestures_.size();
  c.attention_points = requests_.size();
  c.answered = answers_.size();
  for (const auto& [index, object] : answers_) c.recognised += object.has_value() ? 1 : 0;
  return c;
}

}  // namespace pbd::learning
