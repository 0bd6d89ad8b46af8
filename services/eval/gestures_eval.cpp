#include "gestures_eval.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <utility>

namespace pbd::eval {

namespace {

// Labelled utterances of one hand of a recording, from its ground truth.
std::vector<learning::SpotterUtterance> utterances(const sim::GloveRecording& rec, api::Hand hand) {
  std::vector<learning::LabelSpan> spans;
  for (const auto& s : rec.segments) {
    if (s.hand == hand)
      spans.push_back({s.start_s, s.end_s, std::string(sim::to_string(s.primitive))});
  }
  return learning::label_utterances(rec.samples[static_cast<std::size_t>(hand)], hand, spans);
}

/// Adds both hands' utterances of `rec` to `train`.
void add_utterances(const sim::GloveRecording& rec,
                    std::vector<learning::SpotterUtterance>& train) {
  for (int h = 0; h < 2; ++h) {
    for (auto& u : utterances(rec, static_cast<api::Hand>(h))) train.push_back(std::move(u));
  }
}

/// The boundary correction from the training sessions, decoded without one.
learning::BoundaryCorrection fit_boundaries(const GestureEvalOptions& o,
                                            const TrainedSpotter& trained,
                                            const std::vector<sim::GloveRecording>& sessions) {
  learning::NetworkOptions uncorrected_options = trained.network;
  uncorrected_options.boundaries = {};
  const learning::GestureNetwork uncorrected(trained.primitives, uncorrected_options);
  std::vector<learning::SpottedGesture> truth, found;
  std::uint64_t frames = 0;
  double decode_s = 0;
  for (const auto& session : sessions) {
    const auto t = truth_of(session);
    const auto f = spot(uncorrected, session, o.latency, decode_s, frames);
    truth.insert(truth.end(), t.begin(), t.end());
    found.insert(found.end(), f.begin(), f.end());
  }
  return learning::fit_boundary_correction(truth, found);
}

struct Counts {
  int tp = 0, fp = 0, fn = 0;
};

/// The held-out scores, summed over the held-out subjects' recordings.
struct GestureScores {
  std::map<api::Gesture, Counts> counts;
  double start_ms = 0, end_ms = 0, start_bias_ms = 0, end_bias_ms = 0, garbage_minutes = 0;
  int matched = 0, false_alarms = 0;
  int ho_truth = 0, ho_found = 0;
  std::uint64_t frames = 0;
  double decode_s = 0;

  /// Scores what was spotted in `rec` (`found`) against its truth.
  void add(const sim::GloveRecording& rec, const std::vector<learning::SpottedGesture>& found);
};

void GestureScores::add(const sim::GloveRecording& rec,
                        const std::vector<learning::SpottedGesture>& found) {
  const std::vector<learning::SpottedGesture> truth = truth_of(rec);
  for (const auto& seg : rec.segments) {
    if (seg.primitive == sim::Primitive::kGarbage)
      garbage_minutes += (seg.end_s - seg.start_s) / 60;
  }
  std::vector<bool> hit_truth(truth.size(), false), hit_found(found.size(), false);
  for (const auto& [t, i] : learning::match_gestures(truth, found)) {
    hit_truth[t] = hit_found[i] = true;
    ++counts[truth[t].gesture].tp;
    start_ms += 1000 * std::abs(found[i].start_s - truth[t].start_s);
    end_ms += 1000 * std::abs(found[i].end_s - truth[t].end_s);
    start_bias_ms += 1000 * (found[i].start_s - truth[t].start_s);
    end_bias_ms += 1000 * (found[i].end_s - truth[t].end_s);
    ++matched;
  }
  for (std::size_t t = 0; t < truth.size(); ++t) {
    if (!hit_truth[t]) ++counts[truth[t].gesture].fn;
  }
  for (std::size_t i = 0; i < found.size(); ++i) {
    if (!hit_found[i]) {
      ++counts[found[i].gesture].fp;
      ++false_alarms;
    }
  }
  const auto hand_overs = learning::combine_hand_overs(found);
  for (const auto& ho : rec.hand_overs) {
    ++ho_truth;
    for (const auto& f : hand_overs) {
      if (f.giver == ho.giver && f.start_s <= ho.end_s && f.end_s >= ho.start_s) {
        ++ho_found;
        break;
      }
    }
  }
}

/// What the spotter was trained on, and its boundary correction.
void print_training(const GestureEvalOptions& o, std::size_t train_size, int skipped,
                    const learning::NetworkOptions& network_options) {
  const int total = kGloveHeldOut + o.train_subjects;
  std::printf(
      "gesture spotting: training subjects %d-%d (%d isolated demonstrations per gesture and %.0f "
      "s of "
      "continuous motion each; %zu utterances), held-out: subjects 0-%d x %.1f min of both hands, "
      "seed %llu\n\n",
      kGloveHeldOut, total - 1, o.reps, o.continuous_s, train_size, kGloveHeldOut - 1, o.minutes,
      static_cast<unsigned long long>(o.seed));
  std::printf("training utterances the models could not align (left out): %d\n", skipped);
  if (o.correct_boundaries) {
    std::printf("boundary correction fit on the training sessions (start, end, ms):");
    for (int g = 0; g < api::kGestureCount; ++g) {
      std::printf(" %s %+.0f %+.0f;",
                  std::string(api::to_string(static_cast<api::Gesture>(g))).c_str(),
                  1000 * network_options.boundaries.start_s[static_cast<std::size_t>(g)],
                  1000 * network_options.boundaries.end_s[static_cast<std::size_t>(g)]);
    }
    std::printf("\n");
  }
}

/// Per-gesture precision, recall and F1, then every gesture together.
void print_table(std::map<api::Gesture, Counts> counts) {
  std::printf("\n%-16s %9s %9s %9s %6s %6s %6s\n", "gesture", "precision", "recall", "F1", "TP",
              "FP", "FN");
  int tp = 0, fp = 0, fn = 0;
  for (int g = 0; g < api::kGestureCount; ++g) {
    const Counts c = counts[static_cast<api::Gesture>(g)];
    tp += c.tp;
    fp += c.fp;
    fn += c.fn;
    const double p = c.tp + c.fp > 0 ? double(c.tp) / (c.tp + c.fp) : 0;
    const double r = c.tp + c.fn > 0 ? double(c.tp) / (c.tp + c.fn) : 0;
    std::printf("%-16s %9.3f %9.3f %9.3f %6d %6d %6d\n",
                std::string(api::to_string(static_cast<api::Gesture>(g))).c_str(), p, r,
                p + r > 0 ? 2 * p * r / (p + r) : 0, c.tp, c.fp, c.fn);
  }
  const double p = tp + fp > 0 ? double(tp) / (tp + fp) : 0,
               r = tp + fn > 0 ? double(tp) / (tp + fn) : 0;
  std::printf("%-16s %9.3f %9.3f %9.3f %6d %6d %6d\n\n", "all", p, r,
              p + r > 0 ? 2 * p * r / (p + r) : 0, tp, fp, fn);
}

void print_scores(const GestureEvalOptions& o, const GestureScores& s) {
  print_table(s.counts);
  const int matched = s.matched;
  std::printf(
      "mean boundary error of matched gestures: %.0f ms (start %.0f ms, end %.0f ms; mean signed "
      "error "
      "start %+.0f ms, end %+.0f ms)\n",
      matched ? (s.start_ms + s.end_ms) / (2 * matched) : NAN, matched ? s.start_ms / matched : NAN,
      matched ? s.end_ms / matched : NAN, matched ? s.start_bias_ms / matched : NAN,
      matched ? s.end_bias_ms / matched : NAN);
  std::printf("false alarms: %.2f per minute of non-gesture motion (%d in %.1f min)\n",
              s.garbage_minutes > 0 ? s.false_alarms / s.garbage_minutes : NAN, s.false_alarms,
              s.garbage_minutes);
  std::printf("two-hand hand-overs found: %d of %d\n", s.ho_found, s.ho_truth);
  std::printf(
      "streaming decoder (decisions %d frames = %.2f s after a gesture ends): %.0fx real time on "
      "one core\n",
      o.latency, o.latency / 30.0,
      s.decode_s > 0 ? (static_cast<double>(s.frames) / 30.0) / s.decode_s : NAN);
}

}  // namespace

std::vector<learning::SpottedGesture> spot(const learning::GestureNetwork& net,
                                           const sim::GloveRecording& rec, int latency,
                                           double& decode_s, std::uint64_t& frames) {
  std::vector<learning::SpottedGesture> found;
  std::vector<learning::GloveFeature> f;
  std::vector<double> st;
  for (int h = 0; h < 2; ++h) {
    learning::glove_features(rec.samples[static_cast<std::size_t>(h)], static_cast<api::Hand>(h), f,
                             st);
    learning::StreamingSpotter spotter(net, static_cast<api::Hand>(h), latency);
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t t = 0; t < f.size(); ++t) spotter.push(f[t], st[t], found);
    spotter.finish(found);
    decode_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    frames += f.size();
  }
  return found;
}

std::vector<learning::SpottedGesture> truth_of(const sim::GloveRecording& rec) {
  std::vector<learning::SpottedGesture> out;
  out.reserve(rec.gestures.size());
  for (const auto& g : rec.gestures) out.push_back({g.hand, g.gesture, g.start_s, g.end_s, 0.0});
  return out;
}

TrainedSpotter train_spotter(const GestureEvalOptions& o,
                             const std::vector<sim::GloveSubject>& subjects,
                             sim::GloveSimulator& simulator,
                             std::vector<sim::GloveRecording> extra_sessions) {
  const int total = static_cast<int>(subjects.size());
  std::vector<learning::SpotterUtterance> train;
  std::vector<sim::GloveRecording> sessions = std::move(extra_sessions);
  for (const auto& session : sessions) add_utterances(session, train);
  for (int s = kGloveHeldOut; s < total; ++s) {
    for (int g = 0; g < api::kGestureCount; ++g) {
      for (int r = 0; r < o.reps; ++r) {
        for (auto& u : utterances(simulator.isolated(subjects[static_cast<std::size_t>(s)],
                                                     static_cast<api::Gesture>(g)),
                                  api::Hand::kRight)) {
          train.push_back(std::move(u));
        }
      }
    }
    // Continuous motion of both hands too, so that gb learns what the hands
    // do between gestures (holding, transporting) and not only reaches.
    sessions.push_back(simulator.record(subjects[static_cast<std::size_t>(s)], o.continuous_s));
    add_utterances(sessions.back(), train);
  }
  TrainedSpotter out;
  out.utterances = train.size();
  out.primitives = learning::train_spotter_primitives(train, o.training, &out.skipped);
  out.network = o.network;
  if (o.correct_boundaries) out.network.boundaries = fit_boundaries(o, out, sessions);
  if (!o.save_path.empty()) {
    learning::save_spotter(o.save_path, {out.primitives, out.network});
    std::printf("trained spotter (primitives and network options) written to %s\n",
                o.save_path.c_str());
  }
  return out;
}

int eval_gestures(const GestureEvalOptions& o) {
  // Held-out subjects first, recorded by their own simulator, so that the
  // held-out data stay the same whatever the training settings.
  const int total = kGloveHeldOut + o.train_subjects;
  const auto subjects = sim::make_glove_subjects(total, o.seed);
  sim::GloveSimulator simulator(o.seed + 1), held_out_simulator(o.seed + 2);
  TrainedSpotter trained = train_spotter(o, subjects, simulator);
  const std::size_t train_size = trained.utterances;
  const int skipped = trained.skipped;
  const learning::NetworkOptions network_options = trained.network;
  const learning::GestureNetwork net(std::move(trained.primitives), network_options);
  GestureScores scores;
  for (int s = 0; s < kGloveHeldOut; ++s) {
    const sim::GloveRecording rec =
        held_out_simulator.record(subjects[static_cast<std::size_t>(s)], o.minutes * 60);
    scores.add(rec, spot(net, rec, o.latency, scores.decode_s, scores.frames));
  }
  print_training(o, train_size, skipped, network_options);
  print_scores(o, scores);
  return 0;
}

}  // namespace pbd::eval
