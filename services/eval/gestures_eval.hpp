#pragma once

// pbd-eval gestures: glove simulator; training subjects give isolated
// demonstrations of each Table 2 gesture plus continuous motion of both
// hands, labelled from the ground truth (segment boundaries only
// initialise the primitives; embedded training uses the label sequences);
// held-out subjects' continuous recordings are spotted by the streaming
// decoder. Prints per-gesture precision, recall and F1, boundary errors,
// false alarms per minute of non-gesture motion, two-hand hand-overs, and
// decoding speed. The spotter training here is tasks_eval's too.

#include <cstdint>
#include <string>
#include <vector>

#include "pbd/learning/gestures/spotter.hpp"
#include "pbd/learning/gestures/spotter_training.hpp"
#include "pbd/sim/devices/glove.hpp"

namespace pbd::eval {

/// Glove subjects 0..kGloveHeldOut-1 are held out; the others train.
inline constexpr int kGloveHeldOut = 4;

/// What `pbd-eval gestures` trains and measures (and `pbd-eval tasks`'s
/// spotter training).
struct GestureEvalOptions {
  std::uint64_t seed = 1;            ///< simulation seed
  int train_subjects = 12;           ///< training subjects (kGloveHeldOut more are held out)
  int reps = 8;                      ///< isolated demonstrations per gesture and training subject
  double minutes = 2.0;              ///< held-out recording length per subject
  double continuous_s = 240.0;       ///< continuous training motion per training subject, s
  int latency = 30;                  ///< frames between a gesture's end and its decision
  std::string save_path;             ///< write the trained spotter here (empty: not)
  bool correct_boundaries = true;    ///< fit the boundary correction on the training sessions
  learning::NetworkOptions network;  ///< the spotter network (priors)
  learning::SpotterTrainingOptions training;  ///< HMM sizes and iterations
};

/// Both hands of a recording through streaming spotters; adds the decoding
/// time and frame count.
std::vector<learning::SpottedGesture> spot(const learning::GestureNetwork& net,
                                           const sim::GloveRecording& rec, int latency,
                                           double& decode_s, std::uint64_t& frames);

/// The recording's true gestures, as spotted gestures.
std::vector<learning::SpottedGesture> truth_of(const sim::GloveRecording& rec);

/// A trained spotter and what its training used.
struct TrainedSpotter {
  std::vector<learning::NamedHmm<learning::DiagGmmEmission>> primitives;
  learning::NetworkOptions network;
  std::size_t utterances = 0;  ///< training utterances
  int skipped = 0;             ///< utterances the models could not align
};

/// A spotter trained on subjects kGloveHeldOut.. of `subjects`: isolated
/// gestures and continuous motion of each (plus `extra_sessions`, e.g.
/// scripted tasks, for both), with the boundary correction fit on the
/// sessions; written to o.save_path when set.
TrainedSpotter train_spotter(const GestureEvalOptions& o,
                             const std::vector<sim::GloveSubject>& subjects,
                             sim::GloveSimulator& simulator,
                             std::vector<sim::GloveRecording> extra_sessions = {});

/// Trains, spots the held-out subjects' recordings, prints the scores;
/// returns the exit code.
int eval_gestures(const GestureEvalOptions& o);

}  // namespace pbd::eval
