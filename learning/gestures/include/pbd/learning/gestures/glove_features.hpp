#pragma once

// Per-hand glove features of Ogawara et al. §3.3 (Fig. 4): 48 values per
// frame = the 18 joint angles, the 6-D velocity of the hand expressed in the
// previous hand frame, and the deltas of those 24. A left hand's features
// are mirrored into a right hand's, so that one set of models serves both.

#include <Eigen/Core>
#include <cstdint>

#include "pbd/api/hand.hpp"

namespace pbd::learning {

/// Size of a glove feature vector.
inline constexpr int kGloveFeatureDims = 48;
using GloveFeature = Eigen::Matrix<double, kGloveFeatureDims, 1>;

/// Rotation of a hand sensor from its Euler angles (roll, pitch, yaw), z-y-x.
Eigen::Matrix3d glove_rotation(const Eigen::Vector3d& euler);

/// What push() did with a sample.
enum class FeatureStatus {
  kFeature,   ///< `out` holds the feature of this sample
  kWarmup,    ///< first sample (after a start or a reset): no velocity yet
  kRejected,  ///< bad sample (non-finite, or stamp not after the previous): skipped and counted
};

/// Streaming feature extractor for one hand: one sample in, at most one
/// feature out, no allocation. Velocities and deltas use the real time step,
/// so a dropped sample only lengthens it; a gap longer than `max_gap_s`
/// restarts the extractor (counted in resets()).
///
/// The left hand moves as the mirror image of the right (a hand-over goes
/// right for the left hand and left for the right; a pour turns the wrist
/// one way or the other). Its velocity is reflected across the hand frame's
/// y-z plane (api::GloveSample gives the frame): the linear velocity's x
/// and the angular velocity's y and z change sign, an axial vector under a
/// reflection. Joint angles are anatomical and need no mirroring.
class GloveFeatureExtractor {
 public:
  explicit GloveFeatureExtractor(api::Hand hand, double max_gap_s = 0.25);

  /// Feeds one sample; fills `out` when it returns kFeature.
  FeatureStatus push(const api::GloveSample& s, GloveFeature& out);
  /// Forgets the past (e.g. between recordings).
  void reset() noexcept { have_prev_ = false; }

  [[nodiscard]] std::uint64_t rejected() const noexcept { return rejected_; }
  [[nodiscard]] std::uint64_t resets() const noexcept { return resets_; }

 private:
  void remember(const api::GloveSample& s, const Eigen::Matrix3d& r);

  bool mirror_;
  double max_gap_s_;
  bool have_prev_ = false;
  bool have_prev_base_ = false;
  double prev_stamp_ = 0;
  Eigen::Vector3d prev_position_;
  Eigen::Matrix3d prev_rotation_;
  Eigen::Matrix<double, 24, 1> prev_base_;
  std::uint64_t rejected_ = 0;
  std::uint64_t resets_ = 0;
};

}  // namespace pbd::learning
