#pragma once

// pbd-eval session-grasps: the trained grasp recogniser (data/models/grasp.json)
// through pbd-learning's session learner on simulated demonstrations with
// their fingertip-tracker streams: the robot grasp of each learned action
// against the demonstration's true grasp.

#include <cstdint>
#include <string>

namespace CLI {
class App;
}

namespace pbd::eval {

struct SessionGraspsOptions {
  std::string grasps;   ///< grasp recogniser file; empty: <data dir>/models/grasp.json
  std::string spotter;  ///< gesture spotter file; empty: <data dir>/models/spotter.hmm
  std::uint64_t first_seed =
      1001;        ///< demonstration d uses seed first_seed + d (glove and tracker subject 0 of it)
  int demos = 10;  ///< demonstrations, pour and table setting in turn
  double hand_calibration_s = 1.0;  ///< SessionOptions::hand_calibration_s
};

/// Adds the "session-grasps" subcommand to `app`, filling `o`.
CLI::App* add_session_grasps_command(CLI::App& app, SessionGraspsOptions& o);

/// Runs the evaluation and prints per demonstration and in total how many
/// true grasps got an action with the right robot grasp; returns the exit code.
int eval_session_grasps(const SessionGraspsOptions& o);

}  // namespace pbd::eval
