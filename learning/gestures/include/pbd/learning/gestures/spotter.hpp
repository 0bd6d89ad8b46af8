#pragma once

// HMM gesture spotting (Ogawara et al. §3.3, Fig. 5): every gesture of
// Table 2 is a chain of primitive HMMs (e.g. pour = cls roll sp); the
// gestures, the garbage filler gb and the silence sil sit in parallel in a
// loop. A streaming token-passing decoder takes one feature frame at a time
// per hand and reports each gesture a fixed number of frames after it ended
// (bounded latency); spot_offline() runs plain Viterbi over the same
// network, flattened, and is what the streaming decoder must agree with.

#include <array>
#include <limits>
#include <string>
#include <vector>

#include "pbd/api/hand.hpp"
#include "pbd/learning/gestures/glove_features.hpp"
#include "pbd/learning/hmm/hmm_io.hpp"

namespace pbd::learning {

/// Primitive names the network needs, as in Table 2.
inline constexpr std::array<const char*, 9> kPrimitiveNames = {"cls", "prc", "roll", "forw", "opn",
                                                               "ok",  "sp",  "gb",   "sil"};

/// Primitive names of a gesture (Table 2), sp included.
std::vector<std::string> gesture_primitive_names(api::Gesture g);

/// Shifts added to the decoded start and end of each gesture (s, indexed by
/// api::Gesture). A motion is seen only once the hand has moved enough, and
/// its end posture is reached before the motion has quite ended, so the
/// decoded start is late and the end early by an amount typical of each
/// gesture; fit_boundary_correction() measures it on training data.
struct BoundaryCorrection {
  std::array<double, api::kGestureCount> start_s{};
  std::array<double, api::kGestureCount> end_s{};
};

/// Weights of the loop's branches, and the boundary correction.
struct NetworkOptions {
  double gesture_log_prior =
      0.0;  ///< added when entering a gesture branch (an insertion penalty if < 0)
  double garbage_log_prior = 0.0;  ///< added when entering gb
  double silence_log_prior = 0.0;  ///< added when entering sil
  double log_end = -10.0;          ///< log-probability of ending the stream at a branch exit
  BoundaryCorrection boundaries;   ///< applied to every reported gesture (zero: none)
};

/// A spotted gesture of one hand.
struct SpottedGesture {
  api::Hand hand;
  api::Gesture gesture;
  /// Stamp of the frame the hand leaves the gesture's start posture (its
  /// first state), plus the network's BoundaryCorrection start shift, s.
  double start_s;
  /// Stamp of the frame its end posture was reached, plus the end shift
  /// (never before start_s), s.
  double end_s;
  double score;  ///< log-likelihood of the branch over its frames
};

/// The keyword + filler loop built from trained primitive models. Immutable;
/// one network serves both hands.
class GestureNetwork {
 public:
  /// Builds the network from primitives named as kPrimitiveNames (any
  /// order). Throws api::InputError naming a missing primitive or a model
  /// whose dimension is not kGloveFeatureDims.
  GestureNetwork(std::vector<NamedHmm<DiagGmmEmission>> primitives,
                 const NetworkOptions& options = {});

  /// The network as one HMM with the loop folded into its transitions: the
  /// input of spot_offline's plain Viterbi.
  [[nodiscard]] const Transitions& flat() const noexcept { return flat_; }
  [[nodiscard]] int states() const noexcept { return flat_.size(); }

  /// Emission log-likelihoods of one frame for every network state (N).
  void frame_log_likelihoods(const GloveFeature& x, Eigen::VectorXd& out) const;

  // Structure, per network state (used by the decoders).
  struct StateInfo {
    int branch;  ///< index into branches()
    /// First state of its branch. For a gesture it is the start posture:
    /// like the end posture it also explains the still hand before the
    /// gesture, so the gesture starts when the path leaves it.
    bool entry;
    /// Last state of a gesture's last motion primitive (before sp): the hand
    /// has reached the gesture's end posture. Entering it is the gesture's
    /// end boundary: the state goes on to explain the still hand that
    /// follows, so the later move into sp would report the end too late.
    bool final_posture;
  };
  struct Branch {
    std::string name;
    bool is_gesture;
    api::Gesture gesture;  ///< valid when is_gesture
    int first_state;
    int size;
  };
  [[nodiscard]] const std::vector<StateInfo>& info() const noexcept { return info_; }
  [[nodiscard]] const std::vector<Branch>& branches() const noexcept { return branches_; }
  [[nodiscard]] const TransitionGraph& internal() const noexcept { return internal_; }
  /// Within-branch transition probabilities (N x N, dense).
  [[nodiscard]] const Eigen::MatrixXd& internal_a() const noexcept { return internal_a_; }
  /// log P(enter state j from the loop), per state (kLogZero if not an entry).
  [[nodiscard]] const Eigen::VectorXd& log_entry() const noexcept { return log_entry_; }
  /// log P(leave the branch into the loop from state i).
  [[nodiscard]] const Eigen::VectorXd& log_exit() const noexcept { return log_exit_; }
  [[nodiscard]] double log_continue() const noexcept { return log_continue_; }
  [[nodiscard]] double log_end() const noexcept { return log_end_; }
  [[nodiscard]] const std::vector<NamedHmm<DiagGmmEmission>>& primitives() const noexcept {
    return primitives_;
  }
  [[nodiscard]] const BoundaryCorrection& boundaries() const noexcept { return boundaries_; }
  /// A gesture of `branch` decoded over [start_s, end_s], corrected.
  [[nodiscard]] SpottedGesture report(api::Hand hand, int branch, double start_s, double end_s,
                                      double score) const;

 private:
  std::vector<NamedHmm<DiagGmmEmission>> primitives_;
  std::vector<int> state_model_, state_model_state_;  // emission of each network state
  std::vector<std::vector<int>> model_states_;        // network states of each primitive
  std::vector<Branch> branches_;
  std::vector<StateInfo> info_;
  Transitions flat_;
  TransitionGraph internal_;  // within-branch transitions only
  Eigen::MatrixXd internal_a_;
  Eigen::VectorXd log_entry_, log_exit_;
  double log_continue_, log_end_;
  BoundaryCorrection boundaries_;
  mutable Eigen::MatrixXd frame_;     // D x 1 scratch
  mutable Eigen::MatrixXd model_ll_;  // 1 x N_m scratch
};

/// Streaming decoder of one hand: push() one frame at a time; a gesture is
/// reported once `latency_frames` frames have passed after its end posture
/// was reached on the best path (fixed-lag decision), so every gesture is
/// reported at most `latency_frames` + 1 frames after it ends.
/// Allocation-free in steady state.
class StreamingSpotter {
 public:
  StreamingSpotter(const GestureNetwork& network, api::Hand hand, int latency_frames = 30);
  /// Decodes one feature frame stamped `stamp_s`; appends decided gestures
  /// to `out`. A bad frame (a non-finite value, or a stamp not after the
  /// previous frame's) is skipped and counted in rejected(); decoding goes on.
  void push(const GloveFeature& x, double stamp_s, std::vector<SpottedGesture>& out);
  /// Frames skipped as bad.
  [[nodiscard]] std::uint64_t rejected() const noexcept { return rejected_; }
  /// Ends the stream: decides everything left on the best path.
  void finish(std::vector<SpottedGesture>& out);
  [[nodiscard]] std::uint64_t frames() const noexcept { return frames_; }

 private:
  struct Token {
    double score;
    double entry_score;  // score just before the branch was entered
    double entry_stamp;
    int wlr;  // history: index into wlr_, -1 none
  };
  struct Record {  // a gesture completed on some path
    int branch;
    double start_s, end_s, score;
    std::int64_t end_frame;
    int prev;
  };
  // Emits the undecided gestures on the history ending in record `head`
  // that ended at or before `up_to_frame`.
  void decide(int head, std::int64_t up_to_frame, std::vector<SpottedGesture>& out);
  void compact();
  static constexpr std::size_t kCompactAt = 4096;

  const GestureNetwork& net_;
  api::Hand hand_;
  int latency_;
  std::vector<Token> cur_, next_;
  std::vector<Record> wlr_;
  std::vector<int> remap_, chain_;
  Eigen::VectorXd ll_;
  std::uint64_t frames_ = 0;
  std::uint64_t rejected_ = 0;
  double last_stamp_ = 0;
  std::int64_t decided_frame_ = -1;  // records ending at or before this frame were decided
  double last_reported_end_s_ = -std::numeric_limits<double>::infinity();
};

/// Plain Viterbi over GestureNetwork::flat(): the reference result.
std::vector<SpottedGesture> spot_offline(const GestureNetwork& network, api::Hand hand,
                                         const std::vector<GloveFeature>& frames,
                                         const std::vector<double>& stamps);

/// A hand-over across both hands: one hand's hand-over gesture and the other
/// hand's precision grasp overlapping in time (within `slack_s`).
struct TwoHandHandOver {
  api::Hand giver;
  double start_s, end_s;
};
std::vector<TwoHandHandOver> combine_hand_overs(const std::vector<SpottedGesture>& gestures,
                                                double slack_s = 1.0);

/// Pairs each truth gesture with the first unused spotted gesture of the same
/// hand and symbol that overlaps it in time: (truth index, spotted index).
std::vector<std::pair<std::size_t, std::size_t>> match_gestures(
    const std::vector<SpottedGesture>& truth, const std::vector<SpottedGesture>& spotted);

/// The boundary shifts that best bring `spotted` (decoded with no
/// correction) onto `truth` (only hand, gesture, start and end are used):
/// per gesture the median of truth − decoded over the matched pairs (the
/// median, so that a few gestures decoded far off do not pull it), zero for
/// a gesture with no match.
BoundaryCorrection fit_boundary_correction(const std::vector<SpottedGesture>& truth,
                                           const std::vector<SpottedGesture>& spotted);

/// A trained spotter as a file: the primitives and the network options that
/// go with them (priors, the boundary correction fit on the training data).
struct SpotterModel {
  std::vector<NamedHmm<DiagGmmEmission>> primitives;
  NetworkOptions network;
};

/// Writes a pbd.hmm file (hmm_io.hpp) of the primitives with a top-level
/// "network" member {"gesture_log_prior", "garbage_log_prior",
/// "silence_log_prior", "log_end", "boundaries": {"start_s": [6], "end_s": [6]}}
/// (per api::Gesture, s). Atomic like save_models.
void save_spotter(const std::filesystem::path& path, const SpotterModel& model);
/// Reads a file written by save_spotter, or a plain pbd.hmm file of
/// primitives (then the network options are the defaults). Throws
/// ModelFormatError naming the field ("network.boundaries.start_s[2]").
SpotterModel load_spotter(const std::filesystem::path& path);

}  // namespace pbd::learning
