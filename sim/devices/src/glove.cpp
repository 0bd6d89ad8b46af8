#include "pbd/sim/devices/glove.hpp"

#include <algorithm>
#include <cmath>

#include "min_jerk.hpp"

namespace pbd::sim {

namespace {

using api::Gesture;
using api::Hand;
using Joints = Eigen::Matrix<double, api::kGloveJoints, 1>;

// Joint order (api::kGloveJoints): thumb rot, thumb MCP, thumb IP, index MCP,
// index PIP, middle MCP, middle PIP, ring MCP, ring PIP, little MCP, little
// PIP, abduction x4, palm arch, wrist flexion, wrist abduction.
Joints posture(std::initializer_list<double> v) {
  Joints j;
  std::size_t i = 0;
  for (double x : v) j(static_cast<Eigen::Index>(i++)) = x;
  return j;
}
const Joints kOpen = posture(
    {0.3, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.25, 0.2, 0.2, 0.2, 0.1, 0.0, 0.0});
const Joints kRelaxed = posture(
    {0.4, 0.3, 0.3, 0.4, 0.5, 0.45, 0.55, 0.5, 0.6, 0.5, 0.6, 0.15, 0.1, 0.1, 0.1, 0.2, 0.1, 0.0});
const Joints kPower = posture({0.9, 0.8, 0.9, 1.3, 1.4, 1.35, 1.45, 1.35, 1.45, 1.3, 1.4, 0.05,
                               0.05, 0.05, 0.05, 0.4, 0.1, 0.0});
const Joints kPrecision = posture(
    {0.8, 0.5, 0.45, 0.75, 0.65, 0.6, 0.5, 0.5, 0.6, 0.5, 0.6, 0.1, 0.1, 0.1, 0.1, 0.3, 0.0, 0.0});
const Joints kOk = posture(
    {0.9, 0.6, 0.7, 0.9, 1.2, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.3, 0.3, 0.3, 0.3, 0.2, 0.0, 0.0});

struct Pose {
  Joints joints;
  Eigen::Vector3d position;
  Eigen::Vector3d euler;
};

// One movement of one hand: from wherever the hand is to `target` over
// `duration` (smooth), labelled `label`. `new_segment` false continues the
// previous segment (e.g. the way back of forw). `fidget` adds finger
// wiggles.
struct Action {
  Primitive label;
  double duration;
  Pose target;
  bool new_segment = true;
  bool fidget = false;
};

enum class HandState { kOpen, kPower, kPrecision, kOk };

// Builds the action list of both hands.
class Planner {
 public:
  Planner(std::mt19937_64& rng, const GloveSubject& s, const GloveSimOptions& o)
      : rng_(rng), s_(s), o_(o) {
    for (int h = 0; h < 2; ++h) {
      pose_[h] = {kOpen, Eigen::Vector3d(h == 0 ? -0.25 : 0.25, 0.4, 0.1), Eigen::Vector3d::Zero()};
    }
  }

  double uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng_);
  }
  double dur(double nominal) { return nominal * uniform(0.85, 1.15) / s_.speed; }
  Joints scaled(const Joints& target) const { return kOpen + s_.amplitude * (target - kOpen); }

  void push(int h, Primitive label, double duration, const Pose& target, bool new_segment = true,
            bool fidget = false) {
    actions_[h].push_back({label, duration, target, new_segment, fidget});
    pose_[h] = target;
    time_[h] += duration;
  }
  void push_joints(int h, Primitive label, double duration, const Joints& j) {
    Pose p = pose_[h];
    p.joints = j;
    push(h, label, duration, p);
  }

  // Non-gesture motion: a reach, a transport, an idle stretch or fidgeting.
  void garbage(int h, double duration, bool keep_posture) {
    Pose p = pose_[h];
    const double kind = uniform(0, 1);
    if (kind < 0.45) {  // reach / transport
      const double side = h == 0 ? -1 : 1;
      p.position =
          Eigen::Vector3d(side * uniform(0.1, 0.45), uniform(0.25, 0.6), uniform(0.0, 0.25));
      p.euler += Eigen::Vector3d(uniform(-0.3, 0.3), uniform(-0.2, 0.2), uniform(-0.3, 0.3));
      p.euler = p.euler.cwiseMax(-0.8).cwiseMin(0.8);
      if (!keep_posture) p.joints = kOpen + uniform(0.0, 0.6) * (kRelaxed - kOpen);
      push(h, Primitive::kGarbage, duration, p);
    } else if (kind < 0.75 || keep_posture) {  // idle
      push(h, Primitive::kGarbage, duration, p);
    } else {  // fidget
      push(h, Primitive::kGarbage, duration, p, true, true);
    }
  }

  // A gesture of hand h from its current state, then its pause (sp).
  void gesture(int h, Gesture g) {
    switch (g) {
      case Gesture::kPowerGrasp:
        push_joints(h, Primitive::kCls, dur(0.7), scaled(kPower));
        state_[h] = HandState::kPower;
        break;
      case Gesture::kPrecisionGrasp:
        push_joints(h, Primitive::kPrc, dur(0.7), scaled(kPrecision));
        state_[h] = HandState::kPrecision;
        break;
      case Gesture::kPour: {
        push_joints(h, Primitive::kCls, dur(0.7), scaled(kPower));
        Pose p = pose_[h];
        // The wrist turns about the forearm axis (the hand frame's y; see
        // api::GloveSample), the left hand the mirror image of the right.
        p.euler(1) += (h == 0 ? -1 : 1) * 1.3 * s_.amplitude;
        push(h, Primitive::kRoll, dur(0.9), p);
        state_[h] = HandState::kPower;
        break;
      }
      case Gesture::kHandOver: {
        push_joints(h, Primitive::kPrc, dur(0.7), scaled(kPrecision));
        Pose out = pose_[h];
        const Pose back = pose_[h];
        out.position += Eigen::Vector3d((h == 0 ? 1 : -1) * 0.12, 0.22, 0.03) * s_.hand_size;
        push(h, Primitive::kForw, dur(0.6), out);
        push(h, Primitive::kForw, dur(0.6), back, false);
        state_[h] = HandState::kPrecision;
        break;
      }
      case Gesture::kRelease:
        push_joints(h, Primitive::kOpn, dur(0.6), scaled(kOpen));
        state_[h] = HandState::kOpen;
        break;
      case Gesture::kOkSign:
        push_joints(h, Primitive::kOk, dur(0.7), scaled(kOk));
        state_[h] = HandState::kOk;
        break;
    }
    push(h, Primitive::kSp, uniform(0.2, 0.4), pose_[h]);
  }

  // Holds the hand still until `t`. A wait too short to be a motion of its
  // own (under 0.25 s) lengthens the hand's previous movement instead, so
  // that no label lasts only a frame or two.
  void wait_until(int h, double t) {
    const double gap = t - time_[h];
    if (gap <= 1e-9) return;
    if (gap < 0.25 && !actions_[h].empty()) {
      actions_[h].back().duration += gap;
      time_[h] = t;
      return;
    }
    push(h, Primitive::kGarbage, gap, pose_[h]);
  }

  // A gesture the hand can do in its state (release when holding).
  void next(int h) {
    garbage(h, std::max(0.4, std::exponential_distribution<double>(1.0 / o_.mean_gap_s)(rng_)),
            state_[h] != HandState::kOpen && state_[h] != HandState::kOk);
    switch (state_[h]) {
      case HandState::kPower:
      case HandState::kPrecision:
        gesture(h, Gesture::kRelease);
        return;
      case HandState::kOk:
        push_joints(h, Primitive::kGarbage, dur(0.6),
                    kOpen + uniform(0.0, 0.4) * (kRelaxed - kOpen));
        state_[h] = HandState::kOpen;
        return;
      case HandState::kOpen: {
        static constexpr std::array<Gesture, 4> kFromOpen = {
            Gesture::kPowerGrasp, Gesture::kPrecisionGrasp, Gesture::kPour, Gesture::kOkSign};
        gesture(h, kFromOpen[std::uniform_int_distribution<std::size_t>(0, 3)(rng_)]);
        return;
      }
    }
  }

  // Both hands open: giver hands over, the other hand takes with a precision grasp.
  bool hand_over(int giver, std::vector<HandOverEvent>& out) {
    const int taker = 1 - giver;
    if (state_[giver] != HandState::kOpen || state_[taker] != HandState::kOpen) return false;
    const double t0 = std::max(time_[0], time_[1]);
    wait_until(0, t0);
    wait_until(1, t0);
    const double start = time_[giver];
    gesture(giver, Gesture::kHandOver);
    // The taker closes on the object around the end of the forward motion.
    const auto& acts = actions_[giver];
    double forw_out_end = start;
    for (std::size_t i = acts.size() - 4; i < acts.size() - 2; ++i)
      forw_out_end += acts[i].duration;
    const double prc = dur(0.7);
    wait_until(taker, forw_out_end - prc * 0.5);
    gesture(taker, Gesture::kPrecisionGrasp);
    out.push_back({static_cast<Hand>(giver), start, time_[taker]});
    // The giver lets go once the taker holds it.
    wait_until(giver, time_[taker]);
    gesture(giver, Gesture::kRelease);
    return true;
  }

  std::array<std::vector<Action>, 2> actions_;
  std::array<double, 2> time_{0, 0};
  std::array<Pose, 2> pose_;
  std::array<HandState, 2> state_{HandState::kOpen, HandState::kOpen};

 private:
  std::mt19937_64& rng_;
  const GloveSubject& s_;
  const GloveSimOptions& o_;
};

}  // namespace

std::string_view to_string(Primitive p) noexcept {
  static constexpr std::array<std::string_view, kPrimitiveCount> kNames = {
      "cls", "prc", "roll", "forw", "opn", "ok", "sp", "gb", "sil"};
  return kNames[static_cast<std::size_t>(p)];
}

std::vector<Primitive> gesture_primitives(Gesture g) {
  switch (g) {
    case Gesture::kPowerGrasp:
      return {Primitive::kCls, Primitive::kSp};
    case Gesture::kPrecisionGrasp:
      return {Primitive::kPrc, Primitive::kSp};
    case Gesture::kPour:
      return {Primitive::kCls, Primitive::kRoll, Primitive::kSp};
    case Gesture::kHandOver:
      return {Primitive::kPrc, Primitive::kForw, Primitive::kSp};
    case Gesture::kRelease:
      return {Primitive::kOpn, Primitive::kSp};
    case Gesture::kOkSign:
      return {Primitive::kOk, Primitive::kSp};
  }
  return {};
}

std::vector<GloveSubject> make_glove_subjects(int count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> speed(0.6, 1.6), amp(0.85, 1.1), size(0.9, 1.1);
  std::normal_distribution<double> cal(0.0, 0.05);
  std::vector<GloveSubject> out;
  for (int i = 0; i < count; ++i) {
    GloveSubject s;
    s.id = i;
    s.speed = speed(rng);
    s.amplitude = amp(rng);
    s.hand_size = size(rng);
    for (auto& c : s.calibration) c = Joints::NullaryExpr([&] { return cal(rng); });
    out.push_back(s);
  }
  return out;
}

GloveSimulator::GloveSimulator(std::uint64_t seed, GloveSimOptions options)
    : rng_(seed), options_(options) {}

namespace {

// Renders the planned actions to 30 Hz samples with noise and drops, and
// fills the ground truth.
GloveRecording render(const Planner& plan, const GloveSubject& subject, const GloveSimOptions& o,
                      std::mt19937_64& rng, double duration) {
  GloveRecording rec;
  rec.subject = subject.id;
  rec.duration_s = duration;
  std::normal_distribution<double> unit(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  const double dt = 1.0 / o.rate_hz;
  for (int h = 0; h < 2; ++h) {
    const auto& acts = plan.actions_[static_cast<std::size_t>(h)];
    Pose from = {kOpen, Eigen::Vector3d(h == 0 ? -0.25 : 0.25, 0.4, 0.1), Eigen::Vector3d::Zero()};
    double t_act = 0;
    std::size_t a = 0;
    double seg_start = 0;
    Eigen::Matrix<double, api::kGloveJoints, 1> wander = Joints::Zero();
    std::uniform_real_distribution<double> phase(0, 6.28);
    Joints fidget_phase = Joints::NullaryExpr([&] { return phase(rng); });
    for (double t = 0; t < duration && a < acts.size(); t += dt) {
      while (a < acts.size() && t >= t_act + acts[a].duration) {
        from = acts[a].target;
        t_act += acts[a].duration;
        ++a;
        if (a < acts.size() && acts[a].new_segment) {
          rec.segments.push_back({static_cast<Hand>(h), acts[a - 1].label, seg_start, t - dt});
          seg_start = t;
        }
      }
      if (a >= acts.size()) break;
      const Action& act = acts[a];
      const double k = detail::min_jerk((t - t_act) / act.duration);
      Pose p;
      p.joints = from.joints + k * (act.target.joints - from.joints);
      p.position = from.position + k * (act.target.position - from.position);
      p.euler = from.euler + k * (act.target.euler - from.euler);
      if (act.fidget) {
        p.joints += 0.15 * (fidget_phase.array() + 7.0 * t).sin().matrix();
      }
      for (Eigen::Index j = 0; j < api::kGloveJoints; ++j)
        wander(j) = 0.95 * wander(j) + 0.004 * unit(rng);
      if (u(rng) < o.drop_probability) continue;  // a lost sample
      api::GloveSample s;
      s.stamp_s = t;
      s.joints = p.joints + wander + subject.calibration[static_cast<std::size_t>(h)] +
                 Joints::NullaryExpr([&] { return o.joint_noise_rad * unit(rng); });
      s.position =
          p.position + o.position_noise_m * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
      s.euler = p.euler + o.angle_noise_rad * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
      rec.samples[static_cast<std::size_t>(h)].push_back(s);
    }
    const double last = rec.samples[static_cast<std::size_t>(h)].empty()
                            ? 0
                            : rec.samples[static_cast<std::size_t>(h)].back().stamp_s;
    if (a < acts.size() && seg_start <= last)
      rec.segments.push_back({static_cast<Hand>(h), acts[a].label, seg_start, last});
  }
  // Gesture events from the segments: a gesture's primitives then sp.
  for (int h = 0; h < 2; ++h) {
    std::vector<Segment> own;
    for (const auto& s : rec.segments)
      if (s.hand == static_cast<Hand>(h)) own.push_back(s);
    for (std::size_t i = 0; i < own.size(); ++i) {
      for (int g = 0; g < api::kGestureCount; ++g) {
        const auto prims = gesture_primitives(static_cast<Gesture>(g));
        if (i + prims.size() > own.size()) continue;
        bool match = true;
        for (std::size_t k = 0; k < prims.size(); ++k)
          match = match && own[i + k].primitive == prims[k];
        // A longer gesture sharing the prefix (pour vs power grasp) is told
        // apart by the sp position, which the match above already checks.
        if (match)
          rec.gestures.push_back({static_cast<Hand>(h), static_cast<Gesture>(g), own[i].start_s,
                                  own[i + prims.size() - 2].end_s});
      }
    }
  }
  std::sort(rec.gestures.begin(), rec.gestures.end(),
            [](const GestureEvent& a, const GestureEvent& b) { return a.start_s < b.start_s; });
  return rec;
}

}  // namespace

GloveRecording GloveSimulator::record(const GloveSubject& subject, double duration_s) {
  Planner plan(rng_, subject, options_);
  std::vector<HandOverEvent> hand_overs;
  // Silence at the start, then both hands go on until the session ends.
  for (int h = 0; h < 2; ++h)
    plan.push(h, Primitive::kSil, plan.uniform(0.5, 1.0), plan.pose_[static_cast<std::size_t>(h)]);
  while (std::min(plan.time_[0], plan.time_[1]) < duration_s + 5) {
    const int h = plan.time_[0] <= plan.time_[1] ? 0 : 1;
    if (plan.uniform(0, 1) < 0.12 && plan.hand_over(h, hand_overs)) continue;
    plan.next(h);
  }
  GloveRecording rec = render(plan, subject, options_, rng_, duration_s);
  for (const auto& ho : hand_overs) {
    if (ho.end_s < duration_s) rec.hand_overs.push_back(ho);
  }
  // Keep only events that ended inside the recording.
  std::erase_if(rec.gestures, [&](const GestureEvent& g) { return g.end_s >= duration_s - 0.5; });
  return rec;
}

GloveRecording GloveSimulator::isolated(const GloveSubject& subject, Gesture gesture) {
  Planner plan(rng_, subject, options_);
  const int h = 1;
  plan.push(0, Primitive::kSil, 1.0, plan.pose_[0]);
  plan.push(h, Primitive::kSil, plan.uniform(0.4, 0.8), plan.pose_[h]);
  if (gesture == Gesture::kRelease) plan.gesture(h, Gesture::kPowerGrasp);
  plan.garbage(h, plan.uniform(0.5, 1.0), gesture == Gesture::kRelease);
  plan.gesture(h, gesture);
  plan.push(h, Primitive::kSil, plan.uniform(0.4, 0.8), plan.pose_[h]);
  plan.wait_until(0, plan.time_[h]);
  return render(plan, subject, options_, rng_, plan.time_[h]);
}

GloveRecording GloveSimulator::scripted(const GloveSubject& subject,
                                        const std::vector<ScriptedGesture>& steps,
                                        std::vector<ScriptedTiming>* timings) {
  Planner plan(rng_, subject, options_);
  for (int h = 0; h < 2; ++h) {
    plan.push(h, Primitive::kSil, plan.uniform(0.5, 1.0), plan.pose_[static_cast<std::size_t>(h)]);
  }
  for (const auto& step : steps) {
    const int h = static_cast<int>(step.hand);
    const auto hs = static_cast<std::size_t>(h);
    plan.wait_until(h, std::max(plan.time_[0], plan.time_[1]));
    // Reach or transport: an empty hand relaxes a little on the way, a
    // holding hand keeps its grasp.
    Pose target = plan.pose_[hs];
    target.position = step.position;
    target.euler =
        Eigen::Vector3d(plan.uniform(-0.1, 0.1), plan.uniform(-0.1, 0.1), plan.uniform(-0.2, 0.2));
    const bool holding =
        plan.state_[hs] == HandState::kPower || plan.state_[hs] == HandState::kPrecision;
    if (!holding) target.joints = kOpen + plan.uniform(0.0, 0.3) * (kRelaxed - kOpen);
    const double distance = (step.position - plan.pose_[hs].position).norm();
    plan.push(h, Primitive::kGarbage, plan.dur(0.8 + 1.5 * distance), target);
    plan.push(h, Primitive::kGarbage, plan.uniform(0.3, 0.6),
              plan.pose_[hs]);  // settles before the gesture
    if (!holding && step.gesture != Gesture::kRelease) {
      plan.push_joints(h, Primitive::kGarbage, plan.dur(0.3), kOpen);  // opens to take the object
    }
    const double start = plan.time_[hs];
    plan.gesture(h, step.gesture);
    const double end = plan.time_[hs] - plan.actions_[hs].back().duration;  // before sp
    if (timings != nullptr) timings->push_back({start, end});
  }
  const double end = std::max(plan.time_[0], plan.time_[1]) + 0.5;
  for (int h = 0; h < 2; ++h) {
    plan.wait_until(h, end);
    plan.push(h, Primitive::kSil, plan.uniform(0.5, 1.0), plan.pose_[static_cast<std::size_t>(h)]);
  }
  return render(plan, subject, options_, rng_, std::min(plan.time_[0], plan.time_[1]));
}

}  // namespace pbd::sim
