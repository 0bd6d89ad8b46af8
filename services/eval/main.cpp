// pbd-eval: trains pbd's recognisers on simulated training subjects and
// reports on held-out subjects.
//
//   pbd-eval grasps [--seed N] [--train-per-grasp 30] [--test-per-grasp 100] [--clusters 50]
//
// grasps: the tracker simulator's demonstrations of seven human grasps
// (three robot grasps); Ekvall & Kragic's protocol: 30 training
// demonstrations per robot grasp; held-out subjects never seen in training.
// Prints the robot-grasp confusion matrix and error rate with the known
// grasp segment and with the segmentation of eq. 5-6 at the moment the
// object moves, and the error of the found grasp start.

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>

#include "pbd/learning/grasp.hpp"
#include "pbd/sim/tracker.hpp"

namespace {

using pbd::api::HumanGrasp;
using pbd::api::RobotGrasp;
namespace api = pbd::api;

constexpr int kSubjects = 12;
constexpr int kHeldOut = 4;  // the last kHeldOut subjects

// The samples of a demonstration from `from_s` up to the object's movement.
std::vector<api::TrackerSample> until_object_moves(const pbd::sim::GraspDemonstration& d, double from_s) {
  std::vector<api::TrackerSample> out;
  for (const auto& s : d.samples) {
    if (s.stamp_s >= from_s && s.stamp_s <= d.object_moves_s) out.push_back(s);
  }
  return out;
}

struct Confusion {
  std::array<std::array<int, api::kRobotGraspCount>, api::kRobotGraspCount> m{};
  int failed = 0;
  void add(RobotGrasp truth, RobotGrasp got) { ++m[static_cast<std::size_t>(truth)][static_cast<std::size_t>(got)]; }
  [[nodiscard]] int total() const {
    int n = failed;
    for (const auto& r : m)
      for (int v : r) n += v;
    return n;
  }
  [[nodiscard]] double error_rate() const {
    int right = 0;
    for (int k = 0; k < api::kRobotGraspCount; ++k) right += m[static_cast<std::size_t>(k)][static_cast<std::size_t>(k)];
    return 1.0 - static_cast<double>(right) / total();
  }
  void print(const char* title) const {
    std::printf("%s (rows: true robot grasp, columns: recognised)\n%12s", title, "");
    for (int k = 0; k < api::kRobotGraspCount; ++k) std::printf("%11s", std::string(api::to_string(static_cast<RobotGrasp>(k))).c_str());
    std::printf("\n");
    for (int t = 0; t < api::kRobotGraspCount; ++t) {
      std::printf("%12s", std::string(api::to_string(static_cast<RobotGrasp>(t))).c_str());
      for (int k = 0; k < api::kRobotGraspCount; ++k) std::printf("%11d", m[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)]);
      std::printf("\n");
    }
    std::printf("error rate: %.1f %% of %d held-out demonstrations (%d not recognised)\n\n", 100 * error_rate(),
                total(), failed);
  }
};

int eval_grasps(std::uint64_t seed, int train_per_grasp, int test_per_grasp,
                const pbd::learning::GraspRecognizerOptions& options) {
  const auto subjects = pbd::sim::make_subjects(kSubjects, seed);
  pbd::sim::TrackerSimulator sim(seed + 1);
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
        const auto& subject = subjects[static_cast<std::size_t>(first_subject + i % subject_count)];
        out.push_back(sim.demonstrate(subject, humans[static_cast<std::size_t>(i) % humans.size()]));
      }
    }
    return out;
  };
  const auto train = demos(train_per_grasp, 0, kSubjects - kHeldOut);
  const auto test = demos(test_per_grasp, kSubjects - kHeldOut, kHeldOut);

  std::vector<pbd::learning::GraspExample> examples;
  for (const auto& d : train) examples.push_back({until_object_moves(d, d.grasp_start_s - 0.2), d.human, d.robot});
  const auto recognizer = pbd::learning::GraspRecognizer::train(examples, options);

  Confusion known, segmented;
  double start_err_sum = 0;
  int start_err_n = 0, human_right = 0;
  for (const auto& d : test) {
    const auto whole = recognizer.classify(recognizer.postures(until_object_moves(d, d.grasp_start_s - 0.2)));
    if (whole) {
      known.add(d.robot, whole.value().robot);
    } else {
      ++known.failed;
    }
    const auto seg = recognizer.segment_and_classify(until_object_moves(d, 0.0));
    if (seg) {
      segmented.add(d.robot, seg.value().robot);
      human_right += seg.value().human == d.human ? 1 : 0;
      start_err_sum += std::abs(seg.value().start_s - d.grasp_start_s);
      ++start_err_n;
    } else {
      ++segmented.failed;
    }
  }
  std::printf("grasp recognition: %zu training demonstrations (%d per robot grasp, subjects 0-%d), "
              "%zu held-out (subjects %d-%d), seed %llu, L = %d clusters, %d-state HMMs\n\n",
              train.size(), train_per_grasp, kSubjects - kHeldOut - 1, test.size(), kSubjects - kHeldOut,
              kSubjects - 1, static_cast<unsigned long long>(seed), options.clusters, options.states);
  known.print("known grasp segment (eq. 3)");
  segmented.print("segmented at object motion (eq. 5-6)");
  std::printf("human grasp (of 7) right after segmentation: %.1f %%\n", 100.0 * human_right / test.size());
  std::printf("grasp start found within %.0f ms of the truth on average\n",
              start_err_n > 0 ? 1000 * start_err_sum / start_err_n : NAN);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("pbd-eval: train on simulated training subjects, report on held-out subjects");
  app.require_subcommand(1);
  std::uint64_t seed = 1;
  int train_per = 30, test_per = 100;
  pbd::learning::GraspRecognizerOptions options;
  auto* g = app.add_subcommand("grasps", "grasp recognition from the fingertip tracker (Ekvall & Kragic)");
  g->add_option("--seed", seed, "simulation seed");
  g->add_option("--train-per-grasp", train_per, "training demonstrations per robot grasp")->check(CLI::Range(3, 10000));
  g->add_option("--test-per-grasp", test_per, "held-out demonstrations per robot grasp")->check(CLI::Range(1, 100000));
  g->add_option("--clusters", options.clusters, "L, posture clusters (paper: 50)")->check(CLI::Range(2, 1000));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 3;
  }
  try {
    if (g->parsed()) return eval_grasps(seed, train_per, test_per, options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pbd-eval: %s\n", e.what());
    return 1;
  }
  return 3;
}
