#pragma once

// Two CyberGlove-like data gloves with Polhemus-like 6-DOF hand sensors at
// 30 Hz (Ogawara et al. §3.3): the six gestures of Table 2 built from their
// primitives (cls, prc, roll, forw, opn, ok, each followed by a short pause
// sp), embedded at random times in continuous non-gesture motion (reaching,
// transport, idle, fidgeting), both hands at once, with hand-overs across
// the two hands. Subjects differ in calibration, hand size, speed and
// amplitude; sensors are noisy and drop samples now and then. Seeded.

#include <cstdint>
#include <random>
#include <vector>

#include "pbd/api/hand.hpp"

namespace pbd::sim {

/// Primitive motions of Table 2. kSp is the short pause after a gesture;
/// kGarbage marks non-gesture motion, kSil the still hand at the start and end.
enum class Primitive { kCls = 0, kPrc, kRoll, kForw, kOpn, kOk, kSp, kGarbage, kSil };
inline constexpr int kPrimitiveCount = 9;
/// "cls", "prc", "roll", "forw", "opn", "ok", "sp", "gb", "sil".
std::string_view to_string(Primitive p) noexcept;

/// Primitive sequence of a gesture (Table 2), sp included: power grasp =
/// cls sp, pour = cls roll sp, hand-over = prc forw sp, ...
std::vector<Primitive> gesture_primitives(api::Gesture g);

/// How one person moves.
struct GloveSubject {
  int id = 0;
  double speed = 1.0;      ///< 0.6-1.6: durations divide by it
  double amplitude = 1.0;  ///< 0.85-1.1: how far joints move
  double hand_size = 1.0;  ///< 0.9-1.1: scales hand translations
  std::array<Eigen::Matrix<double, api::kGloveJoints, 1>, 2>
      calibration;  ///< joint offsets per hand, rad
};

/// `count` subjects from `seed`, deterministic; split by index into training
/// and held-out subjects as for make_subjects() of the tracker.
std::vector<GloveSubject> make_glove_subjects(int count, std::uint64_t seed);

/// A labelled stretch of one hand's stream.
struct Segment {
  api::Hand hand;
  Primitive primitive;
  double start_s;  ///< first sample
  double end_s;    ///< last sample
};

/// A gesture of one hand, with its time span (sp excluded).
struct GestureEvent {
  api::Hand hand;
  api::Gesture gesture;
  double start_s;
  double end_s;
};

/// A hand-over across both hands: `giver` performs the hand-over gesture
/// while the other hand takes the object with a precision grasp.
struct HandOverEvent {
  api::Hand giver;
  double start_s;
  double end_s;
};

/// Both hands' streams over one session, with the ground truth.
struct GloveRecording {
  std::array<std::vector<api::GloveSample>, 2> samples;  ///< [left, right], 30 Hz with drops
  std::vector<Segment> segments;          ///< every primitive and non-gesture stretch, per hand
  std::vector<GestureEvent> gestures;     ///< per hand
  std::vector<HandOverEvent> hand_overs;  ///< across hands
  int subject = 0;
  double duration_s = 0;
};

/// Simulator settings.
struct GloveSimOptions {
  double rate_hz = 30.0;
  double joint_noise_rad = 0.01;
  double position_noise_m = 0.001;
  double angle_noise_rad = 0.005;
  double drop_probability = 0.01;  ///< chance that a sample is missing
  double mean_gap_s = 2.5;         ///< mean non-gesture time between gestures
};

/// One scripted movement of one hand: go to `position` (world frame, the
/// hand sensor's position), then perform `gesture`.
struct ScriptedGesture {
  api::Hand hand = api::Hand::kRight;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  api::Gesture gesture = api::Gesture::kPowerGrasp;
};

/// When a scripted gesture happened (planned times, s).
struct ScriptedTiming {
  double start_s = 0;  ///< the gesture's first primitive starts
  double end_s = 0;    ///< its last primitive ends (before sp)
};

/// Generates glove recordings. Not thread-safe.
class GloveSimulator {
 public:
  GloveSimulator(std::uint64_t seed, GloveSimOptions options = {});
  /// About `duration_s` seconds of both hands of `subject`.
  GloveRecording record(const GloveSubject& subject, double duration_s);
  /// One isolated gesture of the right hand, with a little non-gesture motion
  /// around it (training material, labelled like record()).
  GloveRecording isolated(const GloveSubject& subject, api::Gesture gesture);
  /// Both hands doing `steps` one after the other: for each, the hand
  /// reaches (or transports what it holds, keeping its grasp) to the step's
  /// position, pauses briefly and performs the gesture, while the other
  /// hand waits still. Silence before and after. `timings` (if given) gets
  /// one entry per step.
  GloveRecording scripted(const GloveSubject& subject, const std::vector<ScriptedGesture>& steps,
                          std::vector<ScriptedTiming>* timings = nullptr);

 private:
  std::mt19937_64 rng_;
  GloveSimOptions options_;
};

}  // namespace pbd::sim
