// pbd-eval: trains pbd's recognisers on simulated training subjects and
// reports on held-out subjects.
//
//   pbd-eval gestures [--seed N] [--reps 3] [--minutes 2] [--continuous 60] [--latency 30]
//   [--save-models F] ... pbd-eval tasks [--seed N] [--demos 3] [--task-reps 2] [--models F]
//   pbd-eval grasps [--seed N] [--train-per-grasp 30] [--test-per-grasp 100] [--clusters 50]
//   [--save-model F] pbd-eval session-grasps [--grasps F] [--spotter F] [--first-seed 1001]
//   [--demos 10]  (session_grasps_eval.cpp) pbd-eval stereo [--scenes 20] [--first-seed 1000]
//   [--width 280 --height 200] [--matcher range-sgm|sgbm|bm|opencv-default] ... pbd-eval objects
//   [--train-scenes 40] [--test-scenes 40] [--first-seed 9000] [--colours 10] [--pictures DIR]
//                    [--no-shape] [--shape-weight W] [--print-failures]
//   pbd-eval photos [--annotations F] [--dir /usr/share/doc/opencv-doc/examples/data] [--pictures
//   DIR] pbd-eval bundle --task pour|table --out DIR [--seed 901] [--fps 5] [--tar]
//   (bundle_cmd.cpp) pbd-eval calibration [--dir /usr/share/doc/opencv-doc/examples/data] [--out
//   calib.yml]
//   (--help lists every option)
//
// gestures: glove simulator; training subjects give isolated demonstrations
// of each Table 2 gesture plus continuous motion of both hands, labelled from
// the ground truth (segment boundaries only initialise the primitives;
// embedded training uses the label sequences); held-out subjects'
// continuous recordings are spotted by the streaming decoder. Prints
// per-gesture precision, recall and F1, boundary errors, false alarms per
// minute of non-gesture motion, two-hand hand-overs, and decoding speed.
//
// tasks: the spotter trained as for gestures (and on scripted tasks of the
// training subjects); held-out subjects perform the scripted table setting
// (Ekvall & Kragic Table I) and pour (Ogawara et al. §6.1); rough model, APs,
// objects from a simulated camera at each AP, abstraction. Prints action
// precision/recall and the share of abstract steps and whole tasks
// recovered, from spotted and from true gestures, and for each subject's
// demonstrations of a task merged.
//
// stereo: the stereo renderer's held-out scenes (seeds 1000 on; tests and
// tuning use lower seeds) through depth, table segmentation and the octomap;
// prints bad-pixel rate, depth error, per-object IoU, occupied-voxel
// agreement and timings (stereo_eval.cpp). calibration: stereo calibration
// from real chessboard photographs (Debian's opencv-doc set by default).
//
// grasps: the tracker simulator's demonstrations of seven human grasps
// (three robot grasps); Ekvall & Kragic's protocol: 30 training
// demonstrations per robot grasp; held-out subjects never seen in training.
// Prints the robot-grasp confusion matrix and error rate with the known
// grasp segment and with the segmentation of eq. 5-6 at the moment the
// object moves, and the error of the found grasp start; --save-model writes
// the trained recogniser (data/models/grasp.json, what pbd-learning uses).
// session-grasps: that file through the session learner pbd-learning runs,
// on simulated pour and table-setting demonstrations with their tracker
// streams (glove and tracker subjects held out).

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "bundle_cmd.hpp"
#include "objects_eval.hpp"
#include "pbd/api/version.hpp"
#include "pbd/learning/gestures/spotter.hpp"
#include "pbd/learning/gestures/spotter_training.hpp"
#include "pbd/learning/grasps/grasp.hpp"
#include "pbd/learning/tasks/abstraction.hpp"
#include "pbd/learning/tasks/merge.hpp"
#include "pbd/learning/tasks/rough_model.hpp"
#include "pbd/sim/devices/glove.hpp"
#include "pbd/sim/devices/task_script.hpp"
#include "pbd/sim/devices/tracker.hpp"
#include "photos_eval.hpp"
#include "session_grasps_eval.hpp"
#include "stereo_eval.hpp"

namespace {

using pbd::api::HumanGrasp;
using pbd::api::RobotGrasp;
namespace api = pbd::api;

constexpr int kSubjects = 12;
constexpr int kHeldOut = 4;  // the last kHeldOut subjects

struct Confusion {
  std::array<std::array<int, api::kRobotGraspCount>, api::kRobotGraspCount> m{};
  int failed = 0;
  void add(RobotGrasp truth, RobotGrasp got) {
    ++m[static_cast<std::size_t>(truth)][static_cast<std::size_t>(got)];
  }
  [[nodiscard]] int total() const {
    int n = failed;
    for (const auto& r : m)
      for (int v : r) n += v;
    return n;
  }
  [[nodiscard]] double error_rate() const {
    int right = 0;
    for (int k = 0; k < api::kRobotGraspCount; ++k)
      right += m[static_cast<std::size_t>(k)][static_cast<std::size_t>(k)];
    return 1.0 - static_cast<double>(right) / total();
  }
  void print(const char* title) const {
    std::printf("%s (rows: true robot grasp, columns: recognised)\n%12s", title, "");
    for (int k = 0; k < api::kRobotGraspCount; ++k)
      std::printf("%11s", std::string(api::to_string(static_cast<RobotGrasp>(k))).c_str());
    std::printf("\n");
    for (int t = 0; t < api::kRobotGraspCount; ++t) {
      std::printf("%12s", std::string(api::to_string(static_cast<RobotGrasp>(t))).c_str());
      for (int k = 0; k < api::kRobotGraspCount; ++k)
        std::printf("%11d", m[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)]);
      std::printf("\n");
    }
    std::printf("error rate: %.1f %% of %d held-out demonstrations (%d not recognised)\n\n",
                100 * error_rate(), total(), failed);
  }
};

int eval_grasps(std::uint64_t seed, int train_per_grasp, int test_per_grasp,
                const pbd::learning::GraspRecognizerOptions& options,
                const std::string& save_path) {
  const auto subjects = pbd::sim::make_subjects(kSubjects, seed);
  pbd::sim::TrackerSimulator sim(seed + 1);
  // Every subject's hand size from a one-second open-hand calibration.
  std::vector<double> hand_size;
  hand_size.reserve(subjects.size());
  for (const auto& s : subjects)
    hand_size.push_back(pbd::learning::open_hand_size(sim.calibration(s)));
  const auto size_of = [&](const pbd::sim::GraspDemonstration& d) {
    return hand_size[static_cast<std::size_t>(d.subject)];
  };
  // Human grasps grouped by the robot grasp they map to, used in turn.
  std::array<std::vector<HumanGrasp>, api::kRobotGraspCount> by_robot;
  for (int g = 0; g < api::kHumanGraspCount; ++g) {
    const auto h = static_cast<HumanGrasp>(g);
    by_robot[static_cast<std::size_t>(pbd::sim::robot_grasp_for(h))].push_back(h);
  }
  const auto demos = [&](int per_robot_grasp, int first_subject, int subject_count) {
    std::vector<pbd::sim::GraspDemonstration> out;
    for (int r = 0; r < api::kRobotGraspCount; ++r) {
      const auto& humans = by_robot[static_cast<std::size_t>(r)];
      for (int i = 0; i < per_robot_grasp; ++i) {
        const auto& subject = subjects[static_cast<std::size_t>(first_subject) +
                                       static_cast<std::size_t>(i % subject_count)];
        out.push_back(
            sim.demonstrate(subject, humans[static_cast<std::size_t>(i) % humans.size()]));
      }
    }
    return out;
  };
  const auto train = demos(train_per_grasp, 0, kSubjects - kHeldOut);
  const auto test = demos(test_per_grasp, kSubjects - kHeldOut, kHeldOut);

  std::vector<pbd::learning::GraspExample> examples;
  examples.reserve(train.size());
  for (const auto& d : train) {
    examples.push_back(
        {pbd::sim::until_object_moves(d, d.grasp_start_s - 0.2), d.human, d.robot, size_of(d)});
  }
  const auto recognizer = pbd::learning::GraspRecognizer::train(examples, options);

  Confusion known, segmented;
  double start_err_sum = 0;
  int start_err_n = 0, human_right = 0;
  for (const auto& d : test) {
    const auto whole = recognizer.classify(
        recognizer.postures(pbd::sim::until_object_moves(d, d.grasp_start_s - 0.2), size_of(d)));
    if (whole) {
      known.add(d.robot, whole.value().robot);
    } else {
      ++known.failed;
    }
    const auto seg =
        recognizer.segment_and_classify(pbd::sim::until_object_moves(d, 0.0), size_of(d));
    if (seg) {
      segmented.add(d.robot, seg.value().robot);
      human_right += seg.value().human == d.human ? 1 : 0;  // never with one model per robot grasp
      start_err_sum += std::abs(seg.value().start_s - d.grasp_start_s);
      ++start_err_n;
    } else {
      ++segmented.failed;
    }
  }
  std::printf(
      "grasp recognition: %zu training demonstrations (%d per robot grasp, subjects 0-%d), "
      "%zu held-out (subjects %d-%d), seed %llu, L = %d clusters, %d-state HMMs, one per %s grasp, "
      "%s\n\n",
      train.size(), train_per_grasp, kSubjects - kHeldOut - 1, test.size(), kSubjects - kHeldOut,
      kSubjects - 1, static_cast<unsigned long long>(seed), options.clusters, options.states,
      options.model_per_robot_grasp ? "robot" : "human",
      options.normalise_hand_size
          ? "features divided by each subject's open-hand size (1 s calibration)"
          : "features in metres (the paper's)");
  known.print("known grasp segment (eq. 3)");
  segmented.print("segmented at object motion (eq. 5-6)");
  if (!options.model_per_robot_grasp) {
    std::printf("human grasp (of 7) right after segmentation: %.1f %%\n",
                100.0 * human_right / static_cast<double>(test.size()));
  }
  std::printf("grasp start found within %.0f ms of the truth on average\n",
              start_err_n > 0 ? 1000 * start_err_sum / start_err_n : NAN);
  if (!save_path.empty()) {
    char error[32];
    std::snprintf(error, sizeof error, "%.1f", 100 * segmented.error_rate());
    const std::string trained_on =
        "pbd-eval grasps --seed " + std::to_string(seed) + " --train-per-grasp " +
        std::to_string(train_per_grasp) + ": tracker simulator subjects 0-" +
        std::to_string(kSubjects - kHeldOut - 1) + " of make_subjects(" +
        std::to_string(kSubjects) + ", " + std::to_string(seed) + "); held-out error (eq. 5-6) " +
        error + " % on subjects " + std::to_string(kSubjects - kHeldOut) + "-" +
        std::to_string(kSubjects - 1);
    recognizer.save(save_path, trained_on);
    std::printf("wrote %s\n", save_path.c_str());
  }
  return 0;
}

// ---------------------------------------------------------------- gestures

namespace learning = pbd::learning;
namespace sim = pbd::sim;

// Labelled utterances of one hand of a recording, from its ground truth.
std::vector<learning::SpotterUtterance> utterances(const sim::GloveRecording& rec, api::Hand hand) {
  std::vector<learning::LabelSpan> spans;
  for (const auto& s : rec.segments) {
    if (s.hand == hand)
      spans.push_back({s.start_s, s.end_s, std::string(sim::to_string(s.primitive))});
  }
  return learning::label_utterances(rec.samples[static_cast<std::size_t>(hand)], hand, spans);
}

/// What `pbd-eval gestures` trains and measures.
struct GestureEval {
  std::uint64_t seed = 1;
  int train_subjects = 12;
  int reps = 8;
  double minutes = 2.0;
  double continuous_s = 240.0;
  int latency = 30;
  std::string save_path;
  bool correct_boundaries = true;
  learning::NetworkOptions network;
  learning::SpotterTrainingOptions training;
};

// Both hands of a recording through streaming spotters; adds the decoding
// time and frame count.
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

// A spotter trained on subjects kHeldOut.. of `subjects`: isolated gestures
// and continuous motion of each (plus `extra_sessions`, e.g. scripted
// tasks, for both), with the boundary correction fit on the sessions.
struct TrainedSpotter {
  std::vector<learning::NamedHmm<learning::DiagGmmEmission>> primitives;
  learning::NetworkOptions network;
  std::size_t utterances = 0;
  int skipped = 0;
};
TrainedSpotter train_spotter(const GestureEval& o, const std::vector<sim::GloveSubject>& subjects,
                             sim::GloveSimulator& simulator,
                             std::vector<sim::GloveRecording> extra_sessions = {}) {
  const int total = static_cast<int>(subjects.size());
  std::vector<learning::SpotterUtterance> train;
  std::vector<sim::GloveRecording> sessions = std::move(extra_sessions);
  for (const auto& session : sessions) {
    for (int h = 0; h < 2; ++h) {
      for (auto& u : utterances(session, static_cast<api::Hand>(h))) train.push_back(std::move(u));
    }
  }
  for (int s = kHeldOut; s < total; ++s) {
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
    for (int h = 0; h < 2; ++h) {
      for (auto& u : utterances(sessions.back(), static_cast<api::Hand>(h)))
        train.push_back(std::move(u));
    }
  }
  TrainedSpotter out;
  out.utterances = train.size();
  out.primitives = learning::train_spotter_primitives(train, o.training, &out.skipped);
  // The boundary correction from the training sessions, decoded without one.
  out.network = o.network;
  if (o.correct_boundaries) {
    out.network.boundaries = {};
    const learning::GestureNetwork uncorrected(out.primitives, out.network);
    std::vector<learning::SpottedGesture> truth, found;
    std::uint64_t frames = 0;
    double decode_s = 0;
    for (const auto& session : sessions) {
      const auto t = truth_of(session);
      const auto f = spot(uncorrected, session, o.latency, decode_s, frames);
      truth.insert(truth.end(), t.begin(), t.end());
      found.insert(found.end(), f.begin(), f.end());
    }
    out.network.boundaries = learning::fit_boundary_correction(truth, found);
  }
  if (!o.save_path.empty()) {
    learning::save_spotter(o.save_path, {out.primitives, out.network});
    std::printf("trained spotter (primitives and network options) written to %s\n",
                o.save_path.c_str());
  }
  return out;
}

int eval_gestures(const GestureEval& o) {
  // Held-out subjects first, recorded by their own simulator, so that the
  // held-out data stay the same whatever the training settings.
  const int total = kHeldOut + o.train_subjects;
  const auto subjects = sim::make_glove_subjects(total, o.seed);
  sim::GloveSimulator simulator(o.seed + 1), held_out_simulator(o.seed + 2);
  TrainedSpotter trained = train_spotter(o, subjects, simulator);
  const std::size_t train_size = trained.utterances;
  const int skipped = trained.skipped;
  const learning::NetworkOptions network_options = trained.network;
  const learning::GestureNetwork net(std::move(trained.primitives), network_options);
  std::uint64_t frames = 0;
  double decode_s = 0;

  struct Counts {
    int tp = 0, fp = 0, fn = 0;
  };
  std::map<api::Gesture, Counts> counts;
  double start_ms = 0, end_ms = 0, start_bias_ms = 0, end_bias_ms = 0, garbage_minutes = 0;
  int matched = 0, false_alarms = 0;
  frames = 0;
  decode_s = 0;
  int ho_truth = 0, ho_found = 0;
  for (int s = 0; s < kHeldOut; ++s) {
    const sim::GloveRecording rec =
        held_out_simulator.record(subjects[static_cast<std::size_t>(s)], o.minutes * 60);
    const std::vector<learning::SpottedGesture> found = spot(net, rec, o.latency, decode_s, frames);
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
  std::printf(
      "gesture spotting: training subjects %d-%d (%d isolated demonstrations per gesture and %.0f "
      "s of "
      "continuous motion each; %zu utterances), held-out: subjects 0-%d x %.1f min of both hands, "
      "seed %llu\n\n",
      kHeldOut, total - 1, o.reps, o.continuous_s, train_size, kHeldOut - 1, o.minutes,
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
  std::printf(
      "mean boundary error of matched gestures: %.0f ms (start %.0f ms, end %.0f ms; mean signed "
      "error "
      "start %+.0f ms, end %+.0f ms)\n",
      matched ? (start_ms + end_ms) / (2 * matched) : NAN, matched ? start_ms / matched : NAN,
      matched ? end_ms / matched : NAN, matched ? start_bias_ms / matched : NAN,
      matched ? end_bias_ms / matched : NAN);
  std::printf("false alarms: %.2f per minute of non-gesture motion (%d in %.1f min)\n",
              garbage_minutes > 0 ? false_alarms / garbage_minutes : NAN, false_alarms,
              garbage_minutes);
  std::printf("two-hand hand-overs found: %d of %d\n", ho_found, ho_truth);
  std::printf(
      "streaming decoder (decisions %d frames = %.2f s after a gesture ends): %.0fx real time on "
      "one core\n",
      o.latency, o.latency / 30.0,
      decode_s > 0 ? (static_cast<double>(frames) / 30.0) / decode_s : NAN);
  return 0;
}

// ---------------------------------------------------------------- tasks

// The camera at an AP, from the simulator's truth: the object resting where
// the hand is about to close.
class SimulatedAnalysis : public learning::DetailedAnalysis {
 public:
  explicit SimulatedAnalysis(const sim::TaskRecording& rec) : rec_(rec) {}
  std::optional<api::ObjectModel> analyse(const api::AttentionPoint& ap) override {
    return rec_.seen_at(ap.stamp_s, ap.position);
  }

 private:
  const sim::TaskRecording& rec_;
};

struct TaskScore {
  int truth_actions = 0, found_actions = 0, matched_actions = 0;
  int steps = 0, correct_steps = 0, extra_steps = 0, tasks = 0, tasks_right = 0;
  void add_task(const api::TaskModel& m, const sim::TaskRecording& rec) {
    const auto& truth = rec.glove.gestures;
    truth_actions += static_cast<int>(truth.size());
    found_actions += static_cast<int>(m.actions.size());
    std::vector<bool> used(m.actions.size(), false);
    for (const auto& g : truth) {
      for (std::size_t i = 0; i < m.actions.size(); ++i) {
        const auto& a = m.actions[i];
        if (!used[i] && api::action_symbol_for(g.gesture) == a.action_symbol.value &&
            api::involves(a.hand.value, g.hand) && a.time_stamp.value.start_s <= g.end_s &&
            a.time_stamp.value.stop_s >= g.start_s) {
          used[i] = true;
          ++matched_actions;
          break;
        }
      }
    }
    add_steps(m, rec.script);
  }
  void add_steps(const api::TaskModel& m, const sim::TaskScript& script) {
    const int ok = sim::steps_as_expected(m, script);
    steps += static_cast<int>(script.expected.size());
    correct_steps += ok;
    ++tasks;
    extra_steps += std::max(0, static_cast<int>(m.steps.size()) - ok);
    tasks_right +=
        ok == static_cast<int>(script.expected.size()) && m.steps.size() == script.expected.size();
  }
  void print(const char* title) const {
    const auto pct = [](int a, int b) { return b > 0 ? 100.0 * a / b : NAN; };
    std::printf("%-44s", title);
    if (truth_actions > 0) {
      std::printf(" actions P %5.1f %% R %5.1f %% |", pct(matched_actions, found_actions),
                  pct(matched_actions, truth_actions));
    } else {
      std::printf(" %28s|", "");
    }
    std::printf(" steps right %5.1f %% (%d/%d), %d wrong or extra | tasks right %5.1f %% (%d/%d)\n",
                pct(correct_steps, steps), correct_steps, steps, extra_steps,
                pct(tasks_right, tasks), tasks_right, tasks);
  }
};

int eval_tasks(const GestureEval& o, int task_reps, int demos, const std::string& models,
               double min_pour_turn_rad) {
  // As for gestures: held-out subjects 0..kHeldOut-1 with their own simulator.
  const int total = kHeldOut + o.train_subjects;
  const auto subjects = sim::make_glove_subjects(total, o.seed);
  sim::GloveSimulator simulator(o.seed + 1), held_out_simulator(o.seed + 3);
  learning::GestureNetwork net = [&] {
    if (!models.empty()) {
      auto m = learning::load_spotter(models);
      return learning::GestureNetwork(std::move(m.primitives), m.network);
    }
    // The training subjects perform the scripted tasks too.
    std::vector<sim::GloveRecording> scripted;
    std::mt19937_64 script_rng(o.seed + 4);
    for (int s = kHeldOut; s < total; ++s) {
      for (int r = 0; r < task_reps; ++r) {
        for (int task = 0; task < 2; ++task) {
          const auto script =
              task == 0 ? sim::table_setting_script(script_rng) : sim::pour_script(script_rng);
          scripted.push_back(
              sim::perform(simulator, subjects[static_cast<std::size_t>(s)], script).glove);
        }
      }
    }
    TrainedSpotter trained = train_spotter(o, subjects, simulator, std::move(scripted));
    return learning::GestureNetwork(std::move(trained.primitives), trained.network);
  }();
  learning::RoughModelOptions rough;
  rough.world_to_table = sim::world_to_table();
  rough.min_pour_turn_rad = min_pour_turn_rad;
  std::mt19937_64 rng(o.seed + 2);
  std::array<TaskScore, 2> spotted, oracle, merged_spotted, merged_oracle;
  std::array<std::string, 2> example;
  for (int s = 0; s < kHeldOut; ++s) {
    for (int task = 0; task < 2; ++task) {
      std::vector<api::TaskModel> from_spotter, from_truth;
      sim::TaskScript last_script;
      // One table layout per subject, demonstrated `demos` times (from other start places).
      std::array<api::RelationKind, 4> sides = {
          api::RelationKind::kBehind, api::RelationKind::kInFrontOf, api::RelationKind::kLeftOf,
          api::RelationKind::kRightOf};
      std::shuffle(sides.begin(), sides.end(), rng);
      for (int d = 0; d < demos; ++d) {
        const auto script =
            task == 0 ? sim::table_setting_script(rng, sides) : sim::pour_script(rng);
        last_script = script;
        const auto rec =
            sim::perform(held_out_simulator, subjects[static_cast<std::size_t>(s)], script);
        const std::string demo_id = "subject-" + std::to_string(s) + "-" +
                                    (task == 0 ? "table" : "pour") + "-" + std::to_string(d);
        api::Provenance prov{demo_id, std::chrono::system_clock::now(),
                             "subject-" + std::to_string(s), api::kVersion};
        const auto truth = truth_of(rec.glove);
        double decode_s = 0;
        std::uint64_t frames = 0;
        for (int path = 0; path < 2; ++path) {
          const auto gestures =
              path == 0 ? spot(net, rec.glove, o.latency, decode_s, frames) : truth;
          auto m = learning::build_rough_model(gestures, rec.glove.samples, demo_id, prov, rough);
          SimulatedAnalysis analysis(rec);
          learning::attach_object_models(m, analysis);
          learning::abstract_task(m);
          (path == 0 ? spotted : oracle)[static_cast<std::size_t>(task)].add_task(m, rec);
          (path == 0 ? from_spotter : from_truth).push_back(std::move(m));
        }
        auto& ex = example[static_cast<std::size_t>(task)];
        if (ex.empty()) {
          const auto actions = [](const api::TaskModel& m) {
            std::string a;
            for (const auto& act : m.actions) {
              a += " " + std::string(api::to_string(act.hand.value)) + ":" +
                   std::string(api::to_string(act.action_symbol.value));
            }
            return a;
          };
          ex = "held-out subject " + std::to_string(s) + ", " + script.name +
               ", from spotted gestures:\n";
          for (const auto& line : learning::describe(from_spotter.back())) ex += "  " + line + "\n";
          ex += "  spotted:" + actions(from_spotter.back()) +
                "\n  true:   " + actions(from_truth.back()) + "\n";
          ex += "  script:";
          for (const auto& e : script.expected) {
            ex += " " + e.object + " " + std::string(api::to_string(e.relation)) +
                  (e.reference.empty() ? "" : " " + e.reference) + ";";
          }
          ex += "\n";
        }
      }
      // The subject's demonstrations of one task merged, against its truth
      // (the same steps in every demonstration).
      if (demos >= 2) {
        const auto mm = learning::merge_demonstrations(from_spotter, "merged");
        merged_spotted[static_cast<std::size_t>(task)].add_steps(mm, last_script);
        merged_oracle[static_cast<std::size_t>(task)].add_steps(
            learning::merge_demonstrations(from_truth, "merged"), last_script);
      }
    }
  }
  std::printf(
      "task models: spotter trained on subjects %d-%d (seed %llu; with %d scripted demonstrations "
      "of each "
      "task each); held-out subjects 0-%d, %d demonstrations of each task each; objects from a "
      "simulated "
      "camera at each AP\n\n",
      kHeldOut, total - 1, static_cast<unsigned long long>(o.seed), models.empty() ? task_reps : 0,
      kHeldOut - 1, demos);
  const char* names[2] = {"table setting (Table I)", "pour (6.1)"};
  for (int t = 0; t < 2; ++t) {
    spotted[static_cast<std::size_t>(t)].print(
        (std::string(names[t]) + ", spotted gestures").c_str());
    oracle[static_cast<std::size_t>(t)].print((std::string(names[t]) + ", true gestures").c_str());
  }
  if (demos >= 2) {
    for (int t = 0; t < 2; ++t) {
      merged_spotted[static_cast<std::size_t>(t)].print(
          (std::string(names[t]) + ", merged, spotted").c_str());
      merged_oracle[static_cast<std::size_t>(t)].print(
          (std::string(names[t]) + ", merged, true").c_str());
    }
  }
  std::printf("\n%s\n%s", example[0].c_str(), example[1].c_str());
  return 0;
}

int run(int argc, char** argv) {
  CLI::App app("pbd-eval: train on simulated training subjects, report on held-out subjects");
  app.require_subcommand(1);
  std::uint64_t seed = 1;
  int train_per = 30, test_per = 100;
  pbd::learning::GraspRecognizerOptions options;
  auto* g = app.add_subcommand("grasps",
                               "grasp recognition from the fingertip tracker (Ekvall & Kragic)");
  g->add_option("--seed", seed, "simulation seed");
  g->add_option("--train-per-grasp", train_per, "training demonstrations per robot grasp")
      ->check(CLI::Range(3, 10000));
  g->add_option("--test-per-grasp", test_per, "held-out demonstrations per robot grasp")
      ->check(CLI::Range(1, 100000));
  g->add_option("--clusters", options.clusters, "L, posture clusters (paper: 50)")
      ->check(CLI::Range(2, 1000));
  bool per_human = false;
  bool metres = false;
  g->add_flag("--metres", metres,
              "fingertip features in metres, as the paper, not divided by the hand size");
  g->add_flag("--per-human-grasp", per_human,
              "one HMM per human grasp instead of one per robot grasp (as the paper trains)");
  std::string grasp_save;
  g->add_option("--save-model", grasp_save,
                "write the trained recogniser to this file (pbd.hmm JSON with the posture "
                "clusters; pbd-learning's "
                "learning.grasp_file)");
  pbd::eval::SessionGraspsOptions sg_options;
  auto* sg = pbd::eval::add_session_grasps_command(app, sg_options);
  GestureEval ge_options;
  auto* ge =
      app.add_subcommand("gestures", "gesture spotting from the data gloves (Ogawara et al.)");
  ge->add_option("--seed", ge_options.seed, "simulation seed");
  ge->add_option("--train-subjects", ge_options.train_subjects,
                 "training subjects (4 more are held out)")
      ->check(CLI::Range(1, 1000));
  ge->add_option("--reps", ge_options.reps,
                 "isolated training demonstrations per gesture and training subject")
      ->check(CLI::Range(1, 100));
  ge->add_option("--minutes", ge_options.minutes, "held-out recording length per subject")
      ->check(CLI::Range(0.2, 600.0));
  ge->add_option("--continuous", ge_options.continuous_s,
                 "seconds of continuous training motion per training subject")
      ->check(CLI::Range(0.0, 3600.0));
  ge->add_option(
      "--save-models", ge_options.save_path,
      "write the trained spotter (primitives and network options) to this file (pbd.hmm JSON)");
  ge->add_option("--latency", ge_options.latency, "frames between a gesture's end and its decision")
      ->check(CLI::Range(0, 100000));
  bool raw_boundaries = false;
  ge->add_flag("--raw-boundaries", raw_boundaries,
               "report the decoded boundaries without the correction fit on training");
  auto& net = ge_options.network;
  auto& tr = ge_options.training;
  ge->add_option("--gesture-log-prior", net.gesture_log_prior,
                 "log weight of entering a gesture (< 0 penalises)");
  ge->add_option("--garbage-log-prior", net.garbage_log_prior, "log weight of entering gb");
  ge->add_option("--iterations", tr.embedded_iterations, "embedded Baum-Welch iterations")
      ->check(CLI::Range(0, 100));
  ge->add_option("--components", tr.gesture_components, "Gaussians per gesture state")
      ->check(CLI::Range(1, 16));
  ge->add_option("--garbage-chains", tr.garbage_chains, "parallel chains of gb")
      ->check(CLI::Range(1, 64));
  ge->add_option("--garbage-states", tr.garbage_states, "states per gb chain")
      ->check(CLI::Range(1, 16));
  ge->add_option("--garbage-components", tr.garbage_components, "Gaussians per gb state")
      ->check(CLI::Range(1, 64));
  ge->add_option("--pause-components", tr.pause_components, "Gaussians of sp")
      ->check(CLI::Range(1, 64));
  ge->add_option("--silence-components", tr.silence_components, "Gaussians per sil state")
      ->check(CLI::Range(1, 64));
  GestureEval ta_options;
  int demos = 3;
  int task_reps = 2;
  std::string models_path;
  auto* ta = app.add_subcommand(
      "tasks", "task models and abstraction from scripted demonstrations (both papers)");
  ta->add_option("--seed", ta_options.seed, "simulation seed");
  ta->add_option("--train-subjects", ta_options.train_subjects,
                 "spotter training subjects (4 more are held out)")
      ->check(CLI::Range(1, 1000));
  ta->add_option("--reps", ta_options.reps,
                 "isolated spotter training demonstrations per gesture and subject")
      ->check(CLI::Range(1, 100));
  ta->add_option("--continuous", ta_options.continuous_s,
                 "seconds of continuous spotter training motion per subject")
      ->check(CLI::Range(0.0, 3600.0));
  ta->add_option("--task-reps", task_reps,
                 "scripted demonstrations of each task per training subject for the spotter")
      ->check(CLI::Range(0, 100));
  ta->add_option("--demos", demos, "demonstrations of each task per held-out subject")
      ->check(CLI::Range(1, 100));
  ta->add_option("--latency", ta_options.latency, "spotter decision lag, frames")
      ->check(CLI::Range(0, 100000));
  double min_pour_turn = learning::RoughModelOptions{}.min_pour_turn_rad;
  ta->add_option(
        "--min-pour-turn", min_pour_turn,
        "a spotted pour that turns the wrist less than this is a power grasp, rad (0: no check)")
      ->check(CLI::Range(0.0, 3.2));
  ta->add_option("--models", models_path,
                 "the spotter from this file (--save-models) instead of training");
  ta->add_option(
      "--save-models", ta_options.save_path,
      "write the trained spotter (primitives and network options) to this file (pbd.hmm JSON)");
  pbd::eval::StereoEvalOptions stereo;
  auto* st = app.add_subcommand(
      "stereo", "stereo depth, table segmentation and octomap on held-out rendered scenes");
  st->add_option("--scenes", stereo.scenes, "held-out scenes")->check(CLI::Range(1, 100000));
  st->add_option("--first-seed", stereo.first_seed,
                 "seed of the first held-out scene (tests and tuning use seeds below 1000)");
  st->add_option("--width", stereo.width, "image width")->check(CLI::Range(64, 4096));
  st->add_option("--height", stereo.height, "image height")->check(CLI::Range(48, 4096));
  st->add_option("--matcher", stereo.matcher, "range-sgm (default), sgbm, bm or opencv-default");
  st->add_option("--table", stereo.table, "ransac or known");
  st->add_option("--resolution", stereo.resolution_m, "octomap resolution, m")
      ->check(CLI::Range(0.002, 0.1));
  bool no_occluder = false;
  st->add_flag("--no-occluder", no_occluder, "no hand and arm over the table");
  std::string calib_dir = "/usr/share/doc/opencv-doc/examples/data", calib_out;
  auto* ca = app.add_subcommand(
      "calibration",
      "stereo calibration from real chessboard photographs (leftNN.jpg, rightNN.jpg)");
  ca->add_option("--dir", calib_dir, "folder of the photographs (Debian's opencv-doc by default)");
  ca->add_option("--out", calib_out,
                 "write the calibration here (OpenCV FileStorage, .yml or .xml)");
  pbd::eval::ObjectEvalOptions objects;
  auto* ob = app.add_subcommand(
      "objects",
      "object recognition (shape + hue + CCH) and CCH localisation on held-out rendered scenes");
  ob->add_option("--train-scenes", objects.train_scenes, "training scenes (seeds 5000 on)")
      ->check(CLI::Range(1, 10000));
  ob->add_option("--test-scenes", objects.test_scenes, "held-out scenes")
      ->check(CLI::Range(1, 100000));
  ob->add_option("--first-seed", objects.test_first_seed,
                 "seed of the first held-out scene (training 5000 on, validation 7000 on)");
  ob->add_option("--colours", objects.colours, "k-means palette size")->check(CLI::Range(1, 16));
  ob->add_option("--vote-tie", objects.localisation.vote_tie,
                 "regions within this fraction of the strongest vote compete on colour")
      ->check(CLI::Range(0.0, 0.99));
  ob->add_option(
      "--window-scales", objects.window_scales,
      "whole-image localisation: search windows of the object's size times each of these");
  ob->add_option("--pictures", objects.pictures_dir,
                 "write PNG pictures of the first held-out views to this folder");
  ob->add_flag("!--no-shape", objects.shape, "recognise by hue + CCH alone (no shape histogram)");
  ob->add_option("--shape-weight", objects.distance.shape_weight,
                 "weight of the shape histogram's mean square distance")
      ->check(CLI::Range(0.0, 100.0));
  ob->add_flag("--print-failures", objects.print_failures,
               "print every misrecognised view and every one placed over 20 mm off");
  pbd::eval::PhotoEvalOptions photos;
  auto* ph = app.add_subcommand("photos",
                                "CCH localisation and colour recognition on real colour "
                                "photographs (opencv-doc's graffiti and Aloe pairs)");
  ph->add_option("--annotations", photos.annotations,
                 "annotation file (default: data/photos/opencv_samples.json)");
  ph->add_option("--dir", photos.images_dir,
                 "folder of the photographs (Debian's opencv-doc by default)");
  ph->add_option("--colours", photos.colours, "k-means palette size")->check(CLI::Range(1, 16));
  ph->add_option("--scales", photos.scales,
                 "search windows: the model box's size times each of these");
  ph->add_option("--grow-fraction", photos.grow_fraction, "region-growing threshold")
      ->check(CLI::Range(0.01, 1.0));
  ph->add_option("--step", photos.step, "scan step")->check(CLI::Range(1, 64));
  ph->add_option(
      "--pictures", photos.pictures_dir,
      "write PNG pictures (vote matrices, model boxes, true scene regions) to this folder");
  pbd::eval::BundleCmdOptions bundle_options;
  auto* bu = pbd::eval::add_bundle_command(app, bundle_options);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 3;
  }
  try {
    options.model_per_robot_grasp = !per_human;
    options.normalise_hand_size = !metres;
    if (g->parsed()) return eval_grasps(seed, train_per, test_per, options, grasp_save);
    if (sg->parsed()) return pbd::eval::eval_session_grasps(sg_options);
    if (ta->parsed()) return eval_tasks(ta_options, task_reps, demos, models_path, min_pour_turn);
    stereo.occluder = !no_occluder;
    if (st->parsed()) return pbd::eval::eval_stereo(stereo);
    if (ca->parsed()) return pbd::eval::eval_calibration(calib_dir, calib_out);
    if (ob->parsed()) return pbd::eval::eval_objects(objects);
    if (ph->parsed()) return pbd::eval::eval_photos(photos);
    if (bu->parsed()) return pbd::eval::run_bundle(bundle_options);
    if (ge->parsed()) {
      ge_options.correct_boundaries = !raw_boundaries;
      return eval_gestures(ge_options);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pbd-eval: %s\n", e.what());
    return 1;
  }
  return 3;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pbd-eval: %s\n", e.what());
    return 1;
  }
}
