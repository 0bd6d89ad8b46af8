#pragma once

// Training of the spotter's nine primitives (cls prc roll forw opn ok sp gb
// sil) as HTK does it: HInit-like initialisation of each primitive from the
// frames of its labelled segments in a bootstrap set, then embedded
// Baum-Welch (HERest) over all utterances using only their label sequences.

#include <string>
#include <vector>

#include "pbd/learning/gestures/glove_features.hpp"
#include "pbd/learning/hmm/hmm_io.hpp"

namespace pbd::learning {

/// One labelled training utterance of one hand.
struct SpotterUtterance {
  Eigen::MatrixXd features;         ///< kGloveFeatureDims x T
  std::vector<std::string> labels;  ///< primitive names in order, e.g. sil gb cls sp gb sil
  /// Frame range [first, last] of each label, for bootstrap initialisation;
  /// may be empty (the utterance is then used for embedded training only).
  std::vector<std::pair<int, int>> spans;
};

/// Model sizes and training effort.
struct SpotterTrainingOptions {
  int gesture_states = 5;  ///< cls prc roll forw opn ok (paper: 5)
  /// Gaussians per state of those: two, as one subject's fast and another's
  /// slow motion give one state two typical speeds.
  int gesture_components = 2;
  /// gb is `garbage_chains` parallel left-right chains of `garbage_states`
  /// states (parallel_chains()), each chain started from one cluster of the
  /// training's non-gesture stretches (holding still, transporting with a
  /// grasp, reaching, fidgeting...). One wide mixture per state instead
  /// pays its component weights on every frame, so that a transport while
  /// holding is explained more cheaply by a gesture's motion states (forw,
  /// roll) than by gb, and is spotted as a hand-over or pour.
  int garbage_chains = 8;
  int garbage_states = 2;      ///< per chain
  int garbage_components = 1;  ///< Gaussians per gb state
  int silence_states = 3;
  int silence_components = 4;
  /// sp follows every gesture, so it holds the end postures of all of them:
  /// a mixture with one component per gesture keeps each posture as sharp
  /// as the gesture's own last state. With one broad Gaussian, a still hand
  /// after a grasp is explained better by the grasp's last state, and the
  /// spotted gesture runs on until the hand moves again.
  int pause_components = 6;
  int embedded_iterations = 8;
};

/// Trains the nine primitives. Utterances that the models cannot produce
/// (a label run shorter than its model) are left out of embedded training;
/// their number goes to `*skipped` if given. Throws api::InputError if a
/// primitive has no bootstrap frames, for a label naming no primitive, or for
/// bad features.
std::vector<NamedHmm<DiagGmmEmission>> train_spotter_primitives(
    const std::vector<SpotterUtterance>& data, const SpotterTrainingOptions& options = {},
    int* skipped = nullptr);

/// A labelled time span of a stream, e.g. from a simulator's ground truth.
struct LabelSpan {
  double start_s;  ///< first sample's stamp
  double end_s;    ///< last sample's stamp
  std::string primitive;
};

/// Features of `samples` labelled with `spans` (sorted, non-overlapping; a
/// frame outside every span is "sil"), cut at label boundaries into
/// utterances of at most `max_frames` frames (a single longer label run stays
/// whole), with spans for bootstrap initialisation.
std::vector<SpotterUtterance> label_utterances(const std::vector<api::GloveSample>& samples,
                                               api::Hand hand, const std::vector<LabelSpan>& spans,
                                               int max_frames = 300);

/// Features of one hand's sample stream through a fresh
/// GloveFeatureExtractor, with the stamp of each feature frame (warm-up and
/// rejected samples give none).
void glove_features(const std::vector<api::GloveSample>& samples, api::Hand hand,
                    std::vector<GloveFeature>& frames, std::vector<double>& stamps);

}  // namespace pbd::learning
