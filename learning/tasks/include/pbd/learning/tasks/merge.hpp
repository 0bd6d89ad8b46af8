#pragma once

// Several demonstrations of one task (Ogawara et al. §3.1 II, the second
// kind of AP analysis): align their hand-action sequences, keep what is
// consistent, drop what only one demonstration did, and keep how much each
// attribute varied (ActionSpread), so that a planner knows which positions
// are tight and which are loose.

#include <string>
#include <vector>

#include "pbd/api/task_model.hpp"

namespace pbd::learning {

/// Settings of the merge.
struct MergeOptions {
  /// An action must be seen in at least this many demonstrations to stay
  /// (2: actions seen in only one of them are dropped).
  int min_support = 2;
  /// Alignment: a start-time difference (relative to each demonstration's
  /// first action) of this much costs as much as a different hand, s.
  double time_scale_s = 4.0;
  /// and so does a position difference of this much, m.
  double position_scale_m = 0.25;
};

/// How the demonstrations were aligned.
struct MergeReport {
  int pivot = 0;             ///< index of the demonstration the others were aligned to (the medoid)
  int kept = 0;              ///< actions in the merged model
  int dropped = 0;           ///< consensus candidates seen in fewer than min_support demonstrations
  std::vector<int> matched;  ///< per demonstration: its actions that went into kept actions
};

/// Merges demonstrations of one task into one model with id `id`. Actions
/// are aligned by Needleman-Wunsch on their action symbols (which must be
/// equal to match), hands, object labels, relative start times and
/// positions, each demonstration against the medoid one; actions of the
/// others that fall between the same two medoid actions with the same symbol
/// form candidates of their own. Each kept action has the majority hand,
/// object label and grasp, mean relative time and mean position, and an
/// ActionSpread. Objects are merged by label. The result has merged_from set,
/// no attention points (times are relative), and is abstracted
/// (abstract_task). Throws api::InputError ("demonstrations") for fewer
/// than two, or min_support outside [1, count].
api::TaskModel merge_demonstrations(const std::vector<api::TaskModel>& demonstrations,
                                    const std::string& id, const MergeOptions& options = {},
                                    MergeReport* report = nullptr);

}  // namespace pbd::learning
