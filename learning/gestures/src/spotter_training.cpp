#include "pbd/learning/gestures/spotter_training.hpp"

#include <map>

#include "pbd/api/error.hpp"
#include "pbd/learning/gestures/spotter.hpp"
#include "pbd/learning/hmm/kmeans.hpp"

namespace pbd::learning {

void glove_features(const std::vector<api::GloveSample>& samples, api::Hand hand,
                    std::vector<GloveFeature>& frames, std::vector<double>& stamps) {
  frames.clear();
  stamps.clear();
  GloveFeatureExtractor fx(hand);
  GloveFeature f;
  for (const auto& s : samples) {
    if (fx.push(s, f) == FeatureStatus::kFeature) {
      frames.push_back(f);
      stamps.push_back(s.stamp_s);
    }
  }
}

std::vector<SpotterUtterance> label_utterances(const std::vector<api::GloveSample>& samples,
                                               api::Hand hand, const std::vector<LabelSpan>& spans,
                                               int max_frames) {
  std::vector<GloveFeature> frames;
  std::vector<double> stamps;
  glove_features(samples, hand, frames, stamps);
  // Label runs over the frames.
  struct Run {
    std::string label;
    int first, last;
  };
  std::vector<Run> runs;
  std::size_t k = 0;
  for (std::size_t t = 0; t < frames.size(); ++t) {
    while (k < spans.size() && stamps[t] > spans[k].end_s + 1e-9) ++k;
    const bool inside = k < spans.size() && stamps[t] >= spans[k].start_s - 1e-9;
    const std::string& label = inside ? spans[k].primitive : std::string("sil");
    // A new run where the label changes, or where a new span of the same label starts.
    const bool new_span = inside && t > 0 && stamps[t - 1] < spans[k].start_s - 1e-9;
    if (runs.empty() || runs.back().label != label || new_span) {
      runs.push_back({label, static_cast<int>(t), static_cast<int>(t)});
    } else {
      runs.back().last = static_cast<int>(t);
    }
  }
  std::vector<SpotterUtterance> out;
  std::size_t r = 0;
  while (r < runs.size()) {
    const int first = runs[r].first;
    std::size_t end = r + 1;
    while (end < runs.size() && runs[end].last - first + 1 <= max_frames) ++end;
    SpotterUtterance u;
    const int last = runs[end - 1].last;
    u.features.resize(kGloveFeatureDims, last - first + 1);
    for (int t = first; t <= last; ++t)
      u.features.col(t - first) = frames[static_cast<std::size_t>(t)];
    for (std::size_t i = r; i < end; ++i) {
      u.labels.push_back(runs[i].label);
      u.spans.push_back({runs[i].first - first, runs[i].last - first});
    }
    out.push_back(std::move(u));
    r = end;
  }
  return out;
}

namespace {

// Starts gb's chains from clusters of its bootstrap stretches: K-means on
// each stretch's mean joint angles and mean speeds (what kind of motion it
// is), then a uniform cut in time within the chain of its cluster.
void init_garbage_chains(DiagGmmEmission& emission, const std::vector<Eigen::MatrixXd>& stretches,
                         int chains, int states_per_chain) {
  Eigen::MatrixXd descriptors(24, static_cast<Eigen::Index>(stretches.size()));
  for (std::size_t q = 0; q < stretches.size(); ++q) {
    const auto& x = stretches[q];
    descriptors.col(static_cast<Eigen::Index>(q)) << x.topRows(18).rowwise().mean(),
        x.middleRows(18, 6).cwiseAbs().rowwise().mean();
  }
  std::vector<int> chain(stretches.size(), 0);
  if (static_cast<int>(stretches.size()) >= chains) {
    const KMeans km = KMeans::fit(descriptors, chains, 1);
    for (std::size_t q = 0; q < stretches.size(); ++q)
      chain[q] = km.nearest(descriptors.col(static_cast<Eigen::Index>(q)));
  } else {
    for (std::size_t q = 0; q < stretches.size(); ++q) chain[q] = static_cast<int>(q) % chains;
  }
  std::vector<std::vector<int>> states(stretches.size());
  for (std::size_t q = 0; q < stretches.size(); ++q) {
    const Eigen::Index T = stretches[q].cols();
    states[q].resize(static_cast<std::size_t>(T));
    for (Eigen::Index t = 0; t < T; ++t) {
      states[q][static_cast<std::size_t>(t)] =
          chain[q] * states_per_chain +
          static_cast<int>(std::min<Eigen::Index>(t * states_per_chain / T, states_per_chain - 1));
    }
  }
  emission.init_segmentation(stretches, states);
}

}  // namespace

std::vector<NamedHmm<DiagGmmEmission>> train_spotter_primitives(
    const std::vector<SpotterUtterance>& data, const SpotterTrainingOptions& o, int* skipped) {
  if (data.empty()) throw api::InputError("data", "empty", "training needs utterances");
  std::vector<NamedHmm<DiagGmmEmission>> models;
  std::map<std::string, int> index;
  for (const char* name : kPrimitiveNames) {
    const std::string n = name;
    int states = o.gesture_states, comps = o.gesture_components;
    if (n == "gb") {
      states = o.garbage_states;
      comps = o.garbage_components;
    } else if (n == "sil") {
      states = o.silence_states;
      comps = o.silence_components;
    } else if (n == "sp") {
      states = 1;
      comps = o.pause_components;
    }
    index[n] = static_cast<int>(models.size());
    if (n == "gb") {
      models.push_back({n,
                        {parallel_chains(o.garbage_chains, states, 0.7),
                         DiagGmmEmission(o.garbage_chains * states, comps, kGloveFeatureDims)}});
      continue;
    }
    // sil may skip a state: silent stretches can be short.
    const int skip = n == "sil" ? 1 : 0;
    models.push_back(
        {n, {left_right(states, skip, 0.7), DiagGmmEmission(states, comps, kGloveFeatureDims)}});
  }

  // Bootstrap: the labelled frames of each primitive.
  std::vector<std::vector<Eigen::MatrixXd>> segments(models.size());
  std::vector<LabeledSequence<DiagGmmEmission>> labelled;
  for (std::size_t u = 0; u < data.size(); ++u) {
    const auto& utt = data[u];
    if (utt.features.rows() != kGloveFeatureDims) {
      throw api::InputError("data[" + std::to_string(u) + "].features",
                            std::to_string(utt.features.rows()) + " rows",
                            "must have " + std::to_string(kGloveFeatureDims));
    }
    std::vector<int> ids;
    for (const auto& l : utt.labels) {
      auto it = index.find(l);
      if (it == index.end())
        throw api::InputError("data[" + std::to_string(u) + "].labels", l, "not a primitive");
      ids.push_back(it->second);
    }
    for (std::size_t k = 0; k < utt.spans.size() && k < ids.size(); ++k) {
      const auto [a, b] = utt.spans[k];
      if (a < 0 || b < a || b >= utt.features.cols()) continue;
      segments[static_cast<std::size_t>(ids[k])].push_back(utt.features.middleCols(a, b - a + 1));
    }
    labelled.push_back({&utt.features, std::move(ids)});
  }
  for (std::size_t m = 0; m < models.size(); ++m) {
    if (segments[m].empty()) {
      throw api::InputError("data", models[m].name, "no bootstrap frames for this primitive");
    }
    if (models[m].name == "gb") {
      init_garbage_chains(models[m].model.emission, segments[m], o.garbage_chains,
                          o.garbage_states);
    } else {
      models[m].model.emission.init_uniform_segmentation(segments[m]);
    }
  }
  // Every model's variance floor from the pooled data, so that a primitive
  // bootstrapped on few frames does not collapse.
  std::vector<Eigen::MatrixXd> all;
  all.reserve(data.size());
  for (const auto& u : data) all.push_back(u.features);
  DiagGmmEmission pooled(1, 1, kGloveFeatureDims);
  pooled.init_uniform_segmentation(all);
  for (auto& m : models) m.model.emission.set_variance_floor(pooled.variance_floor());

  std::vector<Hmm<DiagGmmEmission>> hmms;
  hmms.reserve(models.size());
  for (auto& m : models) hmms.push_back(m.model);
  const TrainingReport report =
      train_embedded(hmms, labelled, {.max_iterations = o.embedded_iterations, .tolerance = 1e-5});
  if (skipped != nullptr) *skipped = report.skipped;
  for (std::size_t m = 0; m < models.size(); ++m) models[m].model = std::move(hmms[m]);
  return models;
}

}  // namespace pbd::learning
