#pragma once

// pbd-eval grasps: the tracker simulator's demonstrations of seven human
// grasps (three robot grasps); Ekvall & Kragic's protocol: 30 training
// demonstrations per robot grasp; held-out subjects never seen in training.
// Prints the robot-grasp confusion matrix and error rate with the known
// grasp segment and with the segmentation of eq. 5-6 at the moment the
// object moves, and the error of the found grasp start; save_path gets
// the trained recogniser (data/models/grasp.json, what pbd-learning uses).

#include <cstdint>
#include <string>

#include "pbd/learning/grasps/grasp.hpp"

namespace pbd::eval {

/// What `pbd-eval grasps` trains and measures.
struct GraspsEvalOptions {
  std::uint64_t seed = 1;                       ///< simulation seed
  int train_per_grasp = 30;                     ///< training demonstrations per robot grasp
  int test_per_grasp = 100;                     ///< held-out demonstrations per robot grasp
  learning::GraspRecognizerOptions recognizer;  ///< clusters, states, models per grasp
  std::string save_path;                        ///< write the trained recogniser here (empty: not)
};

/// Trains on the training subjects, prints the held-out scores; returns
/// the exit code.
int eval_grasps(const GraspsEvalOptions& o);

}  // namespace pbd::eval
