#pragma once

// A Nest-of-Birds-like magnetic tracker on a human hand doing grasps
// (Ekvall & Kragic §IV.A, §VI.B): reference sensor on the back of the hand,
// thumb, index and little fingertips, at 30 Hz. Each demonstration is
// open hand -> reach with preshape -> close -> hold (posture noise) -> the
// object starts moving about 1 s after the grasp closed -> transport.
// Seeded; subjects differ in hand size, calibration, speed and amplitude, and
// are split into training and held-out sets.

#include <cstdint>
#include <random>
#include <vector>

#include "pbd/api/hand.hpp"

namespace pbd::sim {

/// How one person moves.
struct Subject {
  int id = 0;
  double hand_scale = 1.0;                    ///< hand size relative to the model hand, 0.85-1.15
  double speed = 1.0;                         ///< movement speed, 0.6-1.6 (durations divide by it)
  double amplitude = 1.0;                     ///< how far fingers close, 0.92-1.05
  std::array<Eigen::Vector3d, 3> tip_offset;  ///< per-tip calibration offsets, m (hand frame)
};

/// `count` subjects drawn from `seed`, deterministic for a seed. Callers
/// split them by index into training and held-out subjects (pbd-eval holds
/// out the last four), so that no held-out subject is seen in training.
std::vector<Subject> make_subjects(int count, std::uint64_t seed);

/// One grasp demonstration with its ground truth.
struct GraspDemonstration {
  std::vector<api::TrackerSample> samples;              ///< 30 Hz
  api::HumanGrasp human = api::HumanGrasp::kLargeWrap;  ///< grasp performed
  api::RobotGrasp robot = api::RobotGrasp::kWrap;  ///< robot grasp the demonstrator names for it
  int subject = 0;
  double grasp_start_s = 0;   ///< the hand starts to shape for the grasp (end of open-hand idle)
  double closed_s = 0;        ///< the fingers reach the object
  double object_moves_s = 0;  ///< the object starts to move (about 1 s after closed_s)
};

/// The samples of `d` from `from_s` up to the moment the object starts to
/// move: what a recogniser sees of the grasp (from_s = 0 for the whole
/// history, a little before grasp_start_s for the grasp itself).
std::vector<api::TrackerSample> until_object_moves(const GraspDemonstration& d, double from_s);

/// Robot grasp a human grasp maps to (Fig. 5 of Ekvall & Kragic): wraps to
/// wrap, pinch and tripod to precision, spheres to sphere.
api::RobotGrasp robot_grasp_for(api::HumanGrasp g) noexcept;

/// Simulator settings.
struct TrackerSimOptions {
  double rate_hz = 30.0;           ///< sample rate
  double sensor_noise_m = 0.0015;  ///< white noise on every position, sd
  double hold_noise_m = 0.003;     ///< slow posture wander while holding, sd
  double transport_s = 1.0;        ///< how long the sample stream goes on after the object moves
};

/// One grasp of a hand that follow() animates: the fingers preshape from
/// `reach_s`, close over [closing_s, closed_s] (with the same finger model as
/// demonstrate()), hold with posture wander, and open over [open_s, opened_s].
struct FollowedGrasp {
  api::HumanGrasp grasp = api::HumanGrasp::kLargeWrap;  ///< the grasp's finger shape
  double reach_s = 0;                                   ///< preshaping starts, s (stream time)
  double closing_s = 0;                                 ///< closing starts, s
  double closed_s = 0;                                  ///< fingers on the object, s
  double open_s = 0;                                    ///< opening starts, s
  double opened_s = 0;                                  ///< hand open again, s
};

/// Generates grasp demonstrations. Not thread-safe (one random engine).
class TrackerSimulator {
 public:
  TrackerSimulator(std::uint64_t seed, TrackerSimOptions options = {});
  /// One demonstration of `grasp` by `subject`.
  GraspDemonstration demonstrate(const Subject& subject, api::HumanGrasp grasp);
  /// A stream of one hand of `subject` from 0 to `duration_s` at the
  /// options' rate whose back-of-hand sensor follows a data glove's hand
  /// sensor (`glove`: position, and its roll/pitch/yaw turned into this
  /// tracker's hand frame and Euler angles: x along the fingers = the glove's
  /// y), and whose fingertips do `grasps` (in time order, not overlapping),
  /// open in between. For a tracker stream consistent with a scripted glove
  /// demonstration (bundle.hpp). Throws api::InputError for an empty
  /// `glove` or duration_s <= 0.
  std::vector<api::TrackerSample> follow(const Subject& subject,
                                         const std::vector<api::GloveSample>& glove,
                                         const std::vector<FollowedGrasp>& grasps,
                                         double duration_s);
  /// A calibration recording: `subject` holds the hand open and still for
  /// `duration_s` at a random pose (sensor noise and a little fidgeting, as
  /// before a demonstration). Throws api::InputError for duration_s <= 0.
  std::vector<api::TrackerSample> calibration(const Subject& subject, double duration_s = 1.0);

 private:
  std::mt19937_64 rng_;
  TrackerSimOptions options_;
};

}  // namespace pbd::sim
