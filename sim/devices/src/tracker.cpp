#include "pbd/sim/devices/tracker.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>

#include "min_jerk.hpp"
#include "pbd/api/error.hpp"

namespace pbd::sim {

namespace {

using api::HumanGrasp;
using api::RobotGrasp;
using Tips = std::array<Eigen::Vector3d, 3>;

// Hand frame at the back-of-hand sensor: x along the fingers, y towards the
// thumb, z out of the back of the hand (the palm faces -z). Metres, model hand.
const Tips kOpen = {Eigen::Vector3d(0.06, 0.10, -0.02), Eigen::Vector3d(0.18, 0.03, -0.01),
                    Eigen::Vector3d(0.15, -0.05, -0.01)};

struct GraspShape {
  Tips closed;                   // fingertips on the object
  std::array<double, 3> lead{};  // how early each finger closes, 0 (with the others) .. 0.4
  double preshape = 0;           // fraction of the closure reached during the reach
};

GraspShape shape(HumanGrasp g) {
  switch (g) {
    case HumanGrasp::kLargeWrap:
      return {{Eigen::Vector3d(0.09, 0.04, -0.10), Eigen::Vector3d(0.10, 0.00, -0.12),
               Eigen::Vector3d(0.08, -0.05, -0.11)},
              {0.0, 0.1, 0.1},
              0.2};
    case HumanGrasp::kMediumWrap:
      return {{Eigen::Vector3d(0.09, 0.02, -0.08), Eigen::Vector3d(0.09, 0.00, -0.09),
               Eigen::Vector3d(0.07, -0.05, -0.08)},
              {0.0, 0.1, 0.15},
              0.3};
    case HumanGrasp::kSmallWrap:
      return {{Eigen::Vector3d(0.08, 0.00, -0.06), Eigen::Vector3d(0.07, 0.01, -0.06),
               Eigen::Vector3d(0.06, -0.04, -0.05)},
              {0.0, 0.15, 0.2},
              0.35};
    case HumanGrasp::kThumbIndexPinch:
      return {{Eigen::Vector3d(0.13, 0.02, -0.05), Eigen::Vector3d(0.135, 0.02, -0.045),
               Eigen::Vector3d(0.06, -0.04, -0.04)},
              {0.0, 0.0, 0.4},
              0.4};
    case HumanGrasp::kTripod:
      return {{Eigen::Vector3d(0.12, 0.03, -0.06), Eigen::Vector3d(0.13, 0.00, -0.06),
               Eigen::Vector3d(0.08, -0.04, -0.05)},
              {0.0, 0.05, 0.3},
              0.35};
    case HumanGrasp::kPowerSphere:
      return {{Eigen::Vector3d(0.08, 0.07, -0.09), Eigen::Vector3d(0.12, 0.02, -0.09),
               Eigen::Vector3d(0.09, -0.08, -0.08)},
              {0.1, 0.0, 0.0},
              0.25};
    case HumanGrasp::kPrecisionSphere:
      return {{Eigen::Vector3d(0.11, 0.05, -0.05), Eigen::Vector3d(0.15, 0.00, -0.05),
               Eigen::Vector3d(0.12, -0.06, -0.04)},
              {0.1, 0.0, 0.05},
              0.3};
  }
  return shape(HumanGrasp::kLargeWrap);
}

}  // namespace

api::RobotGrasp robot_grasp_for(HumanGrasp g) noexcept {
  switch (g) {
    case HumanGrasp::kLargeWrap:
    case HumanGrasp::kMediumWrap:
    case HumanGrasp::kSmallWrap:
      return RobotGrasp::kWrap;
    case HumanGrasp::kThumbIndexPinch:
    case HumanGrasp::kTripod:
      return RobotGrasp::kPrecision;
    case HumanGrasp::kPowerSphere:
    case HumanGrasp::kPrecisionSphere:
      return RobotGrasp::kSphere;
  }
  return RobotGrasp::kWrap;
}

std::vector<api::TrackerSample> until_object_moves(const GraspDemonstration& d, double from_s) {
  std::vector<api::TrackerSample> out;
  for (const auto& s : d.samples) {
    if (s.stamp_s >= from_s && s.stamp_s <= d.object_moves_s) out.push_back(s);
  }
  return out;
}

std::vector<Subject> make_subjects(int count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> scale(0.85, 1.15), speed(0.6, 1.6), amp(0.92, 1.05);
  std::normal_distribution<double> offset(0.0, 0.004);
  std::vector<Subject> out;
  for (int i = 0; i < count; ++i) {
    Subject s;
    s.id = i;
    s.hand_scale = scale(rng);
    s.speed = speed(rng);
    s.amplitude = amp(rng);
    for (auto& o : s.tip_offset) o = Eigen::Vector3d(offset(rng), offset(rng), offset(rng));
    out.push_back(s);
  }
  return out;
}

TrackerSimulator::TrackerSimulator(std::uint64_t seed, TrackerSimOptions options)
    : rng_(seed), options_(options) {}

GraspDemonstration TrackerSimulator::demonstrate(const Subject& subject, HumanGrasp grasp) {
  std::uniform_real_distribution<double> u(0, 1);
  const auto between = [&](double lo, double hi) { return lo + (hi - lo) * u(rng_); };
  std::normal_distribution<double> unit(0, 1);
  const GraspShape gs = shape(grasp);

  // Phase durations, s (divided by the subject's speed, with per-trial jitter).
  const double idle = between(0.3, 0.8);
  const double reach = between(0.8, 1.4) / subject.speed;
  const double close = between(0.3, 0.6) / subject.speed;
  const double hold = between(0.8, 1.2);
  const double t_start = idle, t_closing = idle + reach, t_closed = t_closing + close;
  const double t_moves = t_closed + hold;
  const double t_end = t_moves + options_.transport_s;

  GraspDemonstration demo;
  demo.human = grasp;
  demo.robot = robot_grasp_for(grasp);
  demo.subject = subject.id;
  demo.grasp_start_s = t_start;
  demo.closed_s = t_closed;
  demo.object_moves_s = t_moves;

  // Hand path in the world: from a start pose to the object, then lifted.
  const Eigen::Vector3d start(between(-0.3, 0.3), between(0.3, 0.5), between(0.15, 0.3));
  const Eigen::Vector3d object(between(-0.3, 0.3), between(0.6, 0.9), between(0.05, 0.15));
  const Eigen::Vector3d euler0(between(-0.6, 0.6), between(-0.4, 0.4), between(-0.5, 0.5));
  const Eigen::Vector3d euler1 =
      euler0 + Eigen::Vector3d(between(-0.5, 0.5), between(-0.3, 0.3), between(-0.4, 0.4));
  const double amplitude = subject.amplitude * between(0.97, 1.03);
  Tips wander{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};

  const double dt = 1.0 / options_.rate_hz;
  for (double t = 0; t < t_end; t += dt) {
    // Closure of each finger: part of it (the preshape) during the reach,
    // the rest during the closing phase, some fingers leading.
    const double reach_u = detail::min_jerk((t - t_start) / reach);
    Tips p;
    for (std::size_t f = 0; f < 3; ++f) {
      const double lead = gs.lead[f];
      const double close_u =
          detail::min_jerk((t - t_closing + lead * close) / (close * (1 - lead) + 1e-9));
      const double c = amplitude * (gs.preshape * reach_u + (1 - gs.preshape) * close_u);
      p[f] =
          subject.hand_scale * (kOpen[f] + c * (gs.closed[f] - kOpen[f])) + subject.tip_offset[f];
    }
    // Posture wander while the hand is closed (a random walk pulled back),
    // and a little fidgeting of the open hand.
    const double wander_sd = t >= t_closed ? options_.hold_noise_m : (t < t_start ? 0.002 : 0.0);
    for (auto& w : wander) {
      for (int k = 0; k < 3; ++k) w(k) = 0.8 * w(k) + wander_sd * unit(rng_) * 0.6;
    }
    const double travel = detail::min_jerk((t - t_start) / (reach + close));
    const double lift = detail::min_jerk((t - t_moves) / options_.transport_s);
    const Eigen::Vector3d ref =
        start + travel * (object - start) + Eigen::Vector3d(0, 0, 0.2 * lift);
    const Eigen::Vector3d euler = euler0 + travel * (euler1 - euler0);
    const Eigen::Matrix3d m = api::tracker_rotation(euler);

    api::TrackerSample s;
    s.stamp_s = t;
    s.reference_position =
        ref + options_.sensor_noise_m * Eigen::Vector3d(unit(rng_), unit(rng_), unit(rng_));
    s.reference_euler = euler;
    for (std::size_t f = 0; f < 3; ++f) {
      s.tips[f] = ref + m * (p[f] + wander[f]) +
                  options_.sensor_noise_m * Eigen::Vector3d(unit(rng_), unit(rng_), unit(rng_));
    }
    demo.samples.push_back(s);
  }
  return demo;
}

std::vector<api::TrackerSample> TrackerSimulator::follow(const Subject& subject,
                                                         const std::vector<api::GloveSample>& glove,
                                                         const std::vector<FollowedGrasp>& grasps,
                                                         double duration_s) {
  if (glove.empty()) throw api::InputError("glove", "[]", "no glove samples to follow");
  if (!(duration_s > 0) || !std::isfinite(duration_s)) {
    throw api::InputError("duration_s", std::to_string(duration_s), "must be > 0 s");
  }
  std::normal_distribution<double> unit(0, 1);
  std::uniform_real_distribution<double> u(0.97, 1.03);
  // The tracker's hand frame in the glove sensor's: x along the fingers
  // (glove y), y towards the thumb (glove -x), z out of the back (glove z).
  Eigen::Matrix3d glove_from_tracker;
  glove_from_tracker << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  Tips wander{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::vector<double> amplitude;
  for (std::size_t g = 0; g < grasps.size(); ++g) amplitude.push_back(subject.amplitude * u(rng_));
  std::vector<api::TrackerSample> out;
  std::size_t gi = 0;  // the glove sample at or after t
  const double dt = 1.0 / options_.rate_hz;
  for (double t = 0; t <= duration_s; t += dt) {
    while (gi + 1 < glove.size() && glove[gi].stamp_s < t) ++gi;
    const auto& b = glove[gi];
    const auto& a = gi > 0 ? glove[gi - 1] : b;
    const double span = b.stamp_s - a.stamp_s;
    const double k = span > 0 ? std::clamp((t - a.stamp_s) / span, 0.0, 1.0) : 0.0;
    const Eigen::Vector3d ref = a.position + k * (b.position - a.position);
    const Eigen::Vector3d ge = a.euler + k * (b.euler - a.euler);
    const Eigen::Matrix3d world_from_glove = (Eigen::AngleAxisd(ge.z(), Eigen::Vector3d::UnitZ()) *
                                              Eigen::AngleAxisd(ge.y(), Eigen::Vector3d::UnitY()) *
                                              Eigen::AngleAxisd(ge.x(), Eigen::Vector3d::UnitX()))
                                                 .toRotationMatrix();
    // tracker_rotation(e) is the sensor-to-world rotation, = (Rz Ry Rx)^T of e.
    const Eigen::Matrix3d m = world_from_glove * glove_from_tracker;
    const Eigen::Vector3d zyx = m.transpose().eulerAngles(2, 1, 0);
    const Eigen::Vector3d euler(zyx(0), zyx(1), zyx(2));
    // The grasp in progress (or the open hand).
    const FollowedGrasp* g = nullptr;
    std::size_t which = 0;
    for (std::size_t i = 0; i < grasps.size(); ++i) {
      if (t >= grasps[i].reach_s && t <= grasps[i].opened_s) {
        g = &grasps[i];
        which = i;
      }
    }
    Tips p;
    bool holding = false;
    for (std::size_t f = 0; f < 3; ++f) {
      double c = 0;
      Eigen::Vector3d closed = kOpen[f];
      if (g != nullptr) {
        const GraspShape gs = shape(g->grasp);
        const double close = std::max(g->closed_s - g->closing_s, 1e-3);
        const double reach_u =
            detail::min_jerk((t - g->reach_s) / std::max(g->closing_s - g->reach_s, 1e-3));
        const double lead = gs.lead[f];
        const double close_u =
            detail::min_jerk((t - g->closing_s + lead * close) / (close * (1 - lead) + 1e-9));
        const double open_u =
            detail::min_jerk((t - g->open_s) / std::max(g->opened_s - g->open_s, 1e-3));
        c = amplitude[which] * (gs.preshape * reach_u + (1 - gs.preshape) * close_u) * (1 - open_u);
        closed = gs.closed[f];
        holding = t >= g->closed_s && t < g->open_s;
      }
      p[f] = subject.hand_scale * (kOpen[f] + c * (closed - kOpen[f])) + subject.tip_offset[f];
    }
    const double wander_sd = holding ? options_.hold_noise_m : 0.002;
    for (auto& w : wander) {
      for (int j = 0; j < 3; ++j) w(j) = 0.8 * w(j) + wander_sd * unit(rng_) * 0.6;
    }
    api::TrackerSample s;
    s.stamp_s = t;
    s.reference_position =
        ref + options_.sensor_noise_m * Eigen::Vector3d(unit(rng_), unit(rng_), unit(rng_));
    s.reference_euler = euler;
    const Eigen::Matrix3d mm = api::tracker_rotation(euler);
    for (std::size_t f = 0; f < 3; ++f) {
      s.tips[f] = ref + mm * (p[f] + wander[f]) +
                  options_.sensor_noise_m * Eigen::Vector3d(unit(rng_), unit(rng_), unit(rng_));
    }
    out.push_back(s);
  }
  return out;
}

std::vector<api::TrackerSample> TrackerSimulator::calibration(const Subject& subject,
                                                              double duration_s) {
  if (!(duration_s > 0) || !std::isfinite(duration_s)) {
    throw api::InputError("duration_s", std::to_string(duration_s),
                          "a calibration must last > 0 s");
  }
  std::uniform_real_distribution<double> u(0, 1);
  const auto between = [&](double lo, double hi) { return lo + (hi - lo) * u(rng_); };
  std::normal_distribution<double> unit(0, 1);
  const Eigen::Vector3d ref(between(-0.3, 0.3), between(0.3, 0.5), between(0.15, 0.3));
  const Eigen::Vector3d euler(between(-0.6, 0.6), between(-0.4, 0.4), between(-0.5, 0.5));
  const Eigen::Matrix3d m = api::tracker_rotation(euler);
  Tips wander{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::vector<api::TrackerSample> out;
  for (double t = 0; t < duration_s; t += 1.0 / options_.rate_hz) {
    api::TrackerSample s;
    s.stamp_s = t;
    s.reference_position =
        ref + options_.sensor_noise_m * Eigen::Vector3d(unit(rng_), unit(rng_), unit(rng_));
    s.reference_euler = euler;
    for (std::size_t f = 0; f < 3; ++f) {
      for (int k = 0; k < 3; ++k) wander[f](k) = 0.8 * wander[f](k) + 0.002 * unit(rng_) * 0.6;
      s.tips[f] = ref + m * (subject.hand_scale * kOpen[f] + subject.tip_offset[f] + wander[f]) +
                  options_.sensor_noise_m * Eigen::Vector3d(unit(rng_), unit(rng_), unit(rng_));
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace pbd::sim
