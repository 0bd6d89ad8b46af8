#pragma once

// pbd-eval tasks: the spotter trained as for gestures (and on scripted
// tasks of the training subjects); held-out subjects perform the scripted
// table setting (Ekvall & Kragic Table I) and pour (Ogawara et al. §6.1);
// rough model, APs, objects from a simulated camera at each AP,
// abstraction. Prints action precision/recall and the share of abstract
// steps and whole tasks recovered, from spotted and from true gestures,
// and for each subject's demonstrations of a task merged.

#include <string>

#include "gestures_eval.hpp"
#include "pbd/learning/tasks/rough_model.hpp"

namespace pbd::eval {

/// What `pbd-eval tasks` trains and measures.
struct TasksEvalOptions {
  GestureEvalOptions spotter;  ///< the spotter's training (as for gestures)
  int task_reps = 2;           ///< scripted demonstrations of each task per training subject
  int demos = 3;               ///< demonstrations of each task per held-out subject
  std::string models;          ///< the spotter from this file instead of training (empty: train)
  /// A spotted pour that turns the wrist less than this is a power grasp, rad.
  double min_pour_turn_rad = learning::RoughModelOptions{}.min_pour_turn_rad;
};

/// Trains (or loads) the spotter, learns the held-out demonstrations,
/// prints the scores and an example of each task; returns the exit code.
int eval_tasks(const TasksEvalOptions& o);

}  // namespace pbd::eval
