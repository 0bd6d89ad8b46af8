#include "grasps_eval.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

#include "pbd/sim/devices/tracker.hpp"

namespace pbd::eval {

namespace {

using api::HumanGrasp;
using api::RobotGrasp;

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

/// The simulated demonstrations: training (subjects 0..kSubjects-kHeldOut-1)
/// and held-out, and every subject's open-hand size.
struct GraspDemos {
  std::vector<sim::GraspDemonstration> train;
  std::vector<sim::GraspDemonstration> test;
  std::vector<double> hand_size;
  [[nodiscard]] double size_of(const sim::GraspDemonstration& d) const {
    return hand_size[static_cast<std::size_t>(d.subject)];
  }
};

GraspDemos simulate_demos(const GraspsEvalOptions& o) {
  const auto subjects = sim::make_subjects(kSubjects, o.seed);
  sim::TrackerSimulator tracker(o.seed + 1);
  GraspDemos out;
  // Every subject's hand size from a one-second open-hand calibration.
  out.hand_size.reserve(subjects.size());
  for (const auto& s : subjects)
    out.hand_size.push_back(learning::open_hand_size(tracker.calibration(s)));
  // Human grasps grouped by the robot grasp they map to, used in turn.
  std::array<std::vector<HumanGrasp>, api::kRobotGraspCount> by_robot;
  for (int g = 0; g < api::kHumanGraspCount; ++g) {
    const auto h = static_cast<HumanGrasp>(g);
    by_robot[static_cast<std::size_t>(sim::robot_grasp_for(h))].push_back(h);
  }
  const auto demos = [&](int per_robot_grasp, int first_subject, int subject_count) {
    std::vector<sim::GraspDemonstration> demos_out;
    for (int r = 0; r < api::kRobotGraspCount; ++r) {
      const auto& humans = by_robot[static_cast<std::size_t>(r)];
      for (int i = 0; i < per_robot_grasp; ++i) {
        const auto& subject = subjects[static_cast<std::size_t>(first_subject) +
                                       static_cast<std::size_t>(i % subject_count)];
        demos_out.push_back(
            tracker.demonstrate(subject, humans[static_cast<std::size_t>(i) % humans.size()]));
      }
    }
    return demos_out;
  };
  out.train = demos(o.train_per_grasp, 0, kSubjects - kHeldOut);
  out.test = demos(o.test_per_grasp, kSubjects - kHeldOut, kHeldOut);
  return out;
}

learning::GraspRecognizer train_recognizer(const GraspDemos& d,
                                           const learning::GraspRecognizerOptions& options) {
  std::vector<learning::GraspExample> examples;
  examples.reserve(d.train.size());
  for (const auto& t : d.train) {
    examples.push_back(
        {sim::until_object_moves(t, t.grasp_start_s - 0.2), t.human, t.robot, d.size_of(t)});
  }
  return learning::GraspRecognizer::train(examples, options);
}

/// The held-out scores: with the known grasp segment and segmented at
/// object motion.
struct GraspScores {
  Confusion known, segmented;
  double start_err_sum = 0;
  int start_err_n = 0, human_right = 0;
};

GraspScores score(const learning::GraspRecognizer& recognizer, const GraspDemos& demos) {
  GraspScores s;
  for (const auto& d : demos.test) {
    const auto whole = recognizer.classify(
        recognizer.postures(sim::until_object_moves(d, d.grasp_start_s - 0.2), demos.size_of(d)));
    if (whole) {
      s.known.add(d.robot, whole.value().robot);
    } else {
      ++s.known.failed;
    }
    const auto seg =
        recognizer.segment_and_classify(sim::until_object_moves(d, 0.0), demos.size_of(d));
    if (seg) {
      s.segmented.add(d.robot, seg.value().robot);
      s.human_right +=
          seg.value().human == d.human ? 1 : 0;  // never with one model per robot grasp
      s.start_err_sum += std::abs(seg.value().start_s - d.grasp_start_s);
      ++s.start_err_n;
    } else {
      ++s.segmented.failed;
    }
  }
  return s;
}

void print_scores(const GraspsEvalOptions& o, const GraspDemos& demos, const GraspScores& s) {
  const auto& options = o.recognizer;
  std::printf(
      "grasp recognition: %zu training demonstrations (%d per robot grasp, subjects 0-%d), "
      "%zu held-out (subjects %d-%d), seed %llu, L = %d clusters, %d-state HMMs, one per %s grasp, "
      "%s\n\n",
      demos.train.size(), o.train_per_grasp, kSubjects - kHeldOut - 1, demos.test.size(),
      kSubjects - kHeldOut, kSubjects - 1, static_cast<unsigned long long>(o.seed),
      options.clusters, options.states, options.model_per_robot_grasp ? "robot" : "human",
      options.normalise_hand_size
          ? "features divided by each subject's open-hand size (1 s calibration)"
          : "features in metres (the paper's)");
  s.known.print("known grasp segment (eq. 3)");
  s.segmented.print("segmented at object motion (eq. 5-6)");
  if (!options.model_per_robot_grasp) {
    std::printf("human grasp (of 7) right after segmentation: %.1f %%\n",
                100.0 * s.human_right / static_cast<double>(demos.test.size()));
  }
  std::printf("grasp start found within %.0f ms of the truth on average\n",
              s.start_err_n > 0 ? 1000 * s.start_err_sum / s.start_err_n : NAN);
}

/// Writes the recogniser to o.save_path with what it was trained on and
/// its held-out error.
void save_recognizer(const GraspsEvalOptions& o, const learning::GraspRecognizer& recognizer,
                     const GraspScores& s) {
  char error[32];
  std::snprintf(error, sizeof error, "%.1f", 100 * s.segmented.error_rate());
  const std::string trained_on =
      "pbd-eval grasps --seed " + std::to_string(o.seed) + " --train-per-grasp " +
      std::to_string(o.train_per_grasp) + ": tracker simulator subjects 0-" +
      std::to_string(kSubjects - kHeldOut - 1) + " of make_subjects(" + std::to_string(kSubjects) +
      ", " + std::to_string(o.seed) + "); held-out error (eq. 5-6) " + error + " % on subjects " +
      std::to_string(kSubjects - kHeldOut) + "-" + std::to_string(kSubjects - 1);
  recognizer.save(o.save_path, trained_on);
  std::printf("wrote %s\n", o.save_path.c_str());
}

}  // namespace

int eval_grasps(const GraspsEvalOptions& o) {
  const GraspDemos demos = simulate_demos(o);
  const auto recognizer = train_recognizer(demos, o.recognizer);
  const GraspScores scores = score(recognizer, demos);
  print_scores(o, demos, scores);
  if (!o.save_path.empty()) save_recognizer(o, recognizer, scores);
  return 0;
}

}  // namespace pbd::eval
