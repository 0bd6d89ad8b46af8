#pragma once

// Grasp recognition from a magnetic fingertip tracker (Ekvall & Kragic
// §IV.A, §V.B): fingertip positions in the hand frame (eq. 1-2), quantised
// into L posture clusters by K-means, one left-right discrete HMM per grasp
// trained with Baum-Welch, classification by the highest likelihood
// (eq. 3), and the grasp's start found when the object starts to move by
// searching the last minSeqL..maxSeqL posture changes (eq. 5-6). The human
// grasp -> robot grasp mapping is learned from the training labels: by
// default one HMM per robot grasp absorbs every human grasp labelled with it.

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pbd/api/hand.hpp"
#include "pbd/api/result.hpp"
#include "pbd/learning/hmm/hmm_io.hpp"
#include "pbd/learning/hmm/kmeans.hpp"
#include "pbd/learning/hmm/training.hpp"

namespace pbd::learning {

/// p = M^T (x - x_r) for thumb, index and little fingertip (eq. 1, M of
/// eq. 2): 9 values, metres, in the frame of the back-of-hand sensor.
/// Throws api::InputError naming the field for a non-finite value.
Eigen::Matrix<double, 9, 1> fingertip_features(const api::TrackerSample& s);

/// Size of a hand from a calibration recording of it held open and still:
/// the mean distance of the three fingertips from the back-of-hand sensor,
/// metres. Hands differ by some ±15 % in size, and a large hand's sphere
/// grasp puts the fingertips where a small hand's wrap does; dividing the
/// fingertip features by it makes the postures comparable across people.
/// Throws api::InputError for no samples or a non-finite value.
double open_hand_size(const std::vector<api::TrackerSample>& open_hand);

/// One training demonstration: the samples of the grasp (from shortly before
/// the hand starts to shape until the object moves) and its labels.
struct GraspExample {
  std::vector<api::TrackerSample> samples;
  api::HumanGrasp human;
  api::RobotGrasp robot;  ///< what the demonstrator says the robot should use
  /// The demonstrator's open_hand_size(), m; must be > 0 when the
  /// recogniser normalises hand size.
  double hand_size_m = 0;
};

/// Parameters; the defaults are the paper's.
struct GraspRecognizerOptions {
  int clusters = 50;             ///< L, posture clusters
  int states = 5;                ///< states of each left-right HMM
  int min_seq = 5;               ///< minSeqL, posture changes
  int max_seq = 20;              ///< maxSeqL, posture changes
  std::uint64_t seed = 1;        ///< K-means seeding and HMM initialisation
  double emission_floor = 1e-5;  ///< smallest posture probability of a state
  /// A new posture counts as a posture change only after it was the nearest
  /// cluster for this many consecutive samples (1: every change counts, as
  /// in the paper). Larger values suppress flicker on a still hand but drop
  /// the short postures of a fast closing hand: on the simulator, 2 already
  /// leaves too few changes for the 5-state models.
  int min_dwell = 1;
  /// One HMM per robot grasp, trained on every demonstration labelled with
  /// it whatever the human grasp (the paper: "trained on the three grasp
  /// types"; `pbd-eval grasps`, seeds 1-8: 0-0.7 % held-out error against
  /// 0-6.7 % for one model per human grasp). false: one HMM per human grasp,
  /// mapped to the robot grasp its demonstrations were labelled with most,
  /// which also names the human grasp.
  bool model_per_robot_grasp = true;
  /// Divide the fingertip features by the hand's open_hand_size(), so that
  /// the clusters and models hold shapes, not sizes (not in the paper; on
  /// the simulator, whose subjects' hands differ by up to ±15 %, it takes
  /// the held-out error of `pbd-eval grasps`, seeds 1-8, from 0-17 % to
  /// 0-0.7 %). false: the paper's metres.
  bool normalise_hand_size = true;
  TrainingOptions training{.max_iterations = 30, .tolerance = 1e-5, .update_transitions = true};
};

/// Posture-change stream: the nearest cluster of each sample, with runs of
/// the same cluster collapsed into one symbol and runs shorter than
/// GraspRecognizerOptions::min_dwell samples dropped.
struct PostureChanges {
  std::vector<int> symbols;
  std::vector<double> stamps;  ///< stamp of the first sample of each run, s
};

/// A recognised grasp.
struct GraspResult {
  std::optional<api::HumanGrasp> human;  ///< nullopt with one model per robot grasp
  api::RobotGrasp robot;
  double log_likelihood = kLogZero;  ///< of the best model on the chosen window
  int window = 0;                    ///< posture changes used (seqL)
  double start_s = 0;                ///< stamp where the chosen window starts: the grasp's start
};

/// Version of the "grasp" member of a grasp model file (GraspRecognizer::save).
inline constexpr int kGraspFormatVersion = 1;

class GraspRecognizer {
 public:
  /// Trains on `examples`. Throws api::InputError for no examples, bad
  /// samples (naming example and sample), or too few samples for K-means.
  static GraspRecognizer train(const std::vector<GraspExample>& examples,
                               const GraspRecognizerOptions& options = {});

  /// Posture changes of a sample stream of a hand of open_hand_size()
  /// `hand_size_m` (ignored without normalise_hand_size). Throws
  /// api::InputError for bad samples or a hand size that is not > 0.
  [[nodiscard]] PostureChanges postures(const std::vector<api::TrackerSample>& samples,
                                        double hand_size_m) const;

  /// Eq. 3 on a whole posture sequence. Fails (as a result, not a throw)
  /// when no model can produce it, e.g. fewer symbols than states.
  [[nodiscard]] api::Result<GraspResult, std::string> classify(const PostureChanges& p) const;

  /// Eq. 5-6: `history` ends at the moment the object starts to move; the
  /// window of the last i posture changes, i in [min_seq, max_seq], that
  /// maximises max_j P(window | model j) L^-(max_seq - i) is the grasp, and
  /// eq. 6 classifies it.
  [[nodiscard]] api::Result<GraspResult, std::string> segment_and_classify(
      const std::vector<api::TrackerSample>& history, double hand_size_m) const;

  /// Robot grasp learned for a human grasp (the most frequent training
  /// label); nullopt for a human grasp never seen in training.
  [[nodiscard]] std::optional<api::RobotGrasp> robot_for(api::HumanGrasp g) const;
  [[nodiscard]] const GraspRecognizerOptions& options() const noexcept { return options_; }

  /// Writes the trained recogniser to `path` atomically: a pbd.hmm file
  /// (hmm_io.hpp, discrete emissions) whose models are named by their grasp
  /// label ("wrap", ... or "large_wrap", ...), with a top-level "grasp"
  /// member {"version": kGraspFormatVersion, "options": {clusters, states,
  /// min_seq, max_seq, seed, emission_floor, min_dwell,
  /// model_per_robot_grasp, normalise_hand_size}, "centres": L rows of 9
  /// (the posture clusters, in the units of the features: divided by the
  /// hand size when normalise_hand_size), "label_counts": {human grasp:
  /// {robot grasp: count}}, "trained_on": `trained_on`}. Throws
  /// std::runtime_error if it cannot be written.
  void save(const std::filesystem::path& path, const std::string& trained_on = "") const;

  /// Reads a file written by save(). Throws ModelFormatError whose field()
  /// names the bad member ("grasp.version", "grasp.centres[3]",
  /// "models[1].emission.prob", ...) and whose message names the file.
  static GraspRecognizer load(const std::filesystem::path& path);

 private:
  GraspRecognizer(GraspRecognizerOptions o, KMeans k) : options_(o), clusters_(std::move(k)) {}
  // Best model for `symbols`: (model index, log-likelihood); index -1 if none can produce them.
  std::pair<int, double> best_model(const std::vector<int>& symbols) const;

  GraspRecognizerOptions options_;
  KMeans clusters_;
  std::vector<Hmm<DiscreteEmission>> models_;
  std::vector<int> model_label_;  // human grasp, or robot grasp with model_per_robot_grasp
  std::array<std::array<int, api::kRobotGraspCount>, api::kHumanGraspCount> label_counts_{};
};

}  // namespace pbd::learning
