#include "session_grasps_eval.hpp"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "pbd/api/objects.hpp"
#include "pbd/bundle/bundle.hpp"
#include "pbd/learning/session/session.hpp"
#include "pbd/learning/tasks/rough_model.hpp"
#include "pbd/sim/demonstration/demonstration.hpp"
#include "pbd/sim/devices/task_script.hpp"

namespace pbd::eval {

CLI::App* add_session_grasps_command(CLI::App& app, SessionGraspsOptions& o) {
  auto* c = app.add_subcommand(
      "session-grasps",
      "robot grasps of learned actions: the grasp file through pbd-learning's session learner "
      "on simulated demonstrations with tracker streams");
  c->add_option(
      "--grasps", o.grasps,
      "grasp recogniser (pbd-eval grasps --save-model); default <data>/models/grasp.json");
  c->add_option("--spotter", o.spotter, "gesture spotter; default <data>/models/spotter.hmm");
  c->add_option("--first-seed", o.first_seed,
                "seed of the first demonstration (its glove and tracker subjects are held out from "
                "both models' "
                "training, which use seed 1)")
      ->check(CLI::Range(2, 1 << 30));
  c->add_option("--demos", o.demos, "demonstrations (pour and table setting in turn)")
      ->check(CLI::Range(1, 10000));
  c->add_option("--hand-calibration", o.hand_calibration_s, "learning.hand_calibration_s, s")
      ->check(CLI::Range(0.05, 10.0));
  return c;
}

namespace {

/// A simulated demonstration through the session learner: the learned
/// model and the demonstration's truth.
struct LearnedDemonstration {
  api::TaskModel model;
  nlohmann::json truth;
};

LearnedDemonstration learn_demonstration(const learning::GestureNetwork& network,
                                         const learning::GraspRecognizer& recognizer,
                                         const SessionGraspsOptions& o, std::uint64_t seed,
                                         const std::string& task) {
  const sim::TaskRecording rec = sim::simulate_demonstration(task, seed);
  sim::DemonstrationRenderOptions ro;
  ro.fps = 1;  // frames are not used
  ro.tracker_seed = seed;
  const sim::DemonstrationRenderer renderer(rec, ro);
  const bundle::BundleStreams streams = renderer.streams();
  auto truth = nlohmann::json::parse(renderer.info("eval", task).truth_json);

  learning::SessionOptions so;
  so.rough.world_to_table = sim::world_to_table();
  so.hand_calibration_s = o.hand_calibration_s;
  learning::SessionLearner learner(network, so, &recognizer);
  std::vector<learning::AttentionRequest> requests;
  for (const auto& item : bundle::playback_order(streams, {})) {
    const auto h = static_cast<std::size_t>(item.hand);
    if (item.kind == bundle::PlaybackKind::kGlove)
      learner.push(item.hand, streams.glove[h][item.index], requests);
    if (item.kind == bundle::PlaybackKind::kTracker)
      learner.push_tracker(item.hand, (*streams.tracker)[h][item.index]);
  }
  learner.finish(requests);
  return {learner.build("eval", {"eval", {}, "eval", "eval"}), std::move(truth)};
}

/// The learned action that took the object of true grasp `g`: the hand's
/// object-taking action whose span overlaps the closing (nearest start
/// wins); null when there is none.
const api::HandAction* action_for(const api::TaskModel& model, const std::vector<api::Hand>& hands,
                                  const nlohmann::json& g) {
  const auto hand = g.at("hand") == "left" ? api::Hand::kLeft : api::Hand::kRight;
  const double closing = g.at("closing_s").get<double>();
  const double moves = g.at("object_moves_s").get<double>();
  const api::HandAction* found = nullptr;
  for (std::size_t i = 0; i < model.actions.size(); ++i) {
    const auto& a = model.actions[i];
    const auto& t = a.time_stamp.value;
    if (hands[i] != hand || !learning::takes_object(a.action_symbol.value)) continue;
    if (t.stop_s < closing - 0.5 || t.start_s > moves + 0.5) continue;
    if (found == nullptr ||
        std::abs(t.start_s - closing) < std::abs(found->time_stamp.value.start_s - closing))
      found = &a;
  }
  return found;
}

/// The true grasps against the learned actions' robot grasps.
struct GraspTally {
  std::array<std::array<int, api::kRobotGraspCount + 1>, api::kRobotGraspCount>
      confusion{};  // last column: none
  int grasps = 0, right = 0, missed = 0;

  /// Scores one demonstration; returns its line (" cup wrap->wrap ...").
  std::string add(const LearnedDemonstration& d);
  void print() const;
};

std::string GraspTally::add(const LearnedDemonstration& d) {
  const auto hands = learning::acting_hands(d.model);
  std::string line;
  for (const auto& g : d.truth.at("tracker_grasps")) {
    ++grasps;
    const auto want = *api::robot_grasp_from_string(g.at("robot_grasp").get<std::string>());
    const api::HandAction* found = action_for(d.model, hands, g);
    std::string got = "missed";
    if (found == nullptr) {
      ++missed;
    } else {
      const int col =
          found->robot_grasp ? static_cast<int>(*found->robot_grasp) : api::kRobotGraspCount;
      ++confusion[static_cast<std::size_t>(want)][static_cast<std::size_t>(col)];
      right += found->robot_grasp == want ? 1 : 0;
      got = found->robot_grasp ? std::string(api::to_string(*found->robot_grasp)) : "none";
    }
    line += " " + g.at("object").get<std::string>() + " " + std::string(api::to_string(want)) +
            "->" + got;
  }
  return line;
}

void GraspTally::print() const {
  std::printf("\nconfusion (rows: true robot grasp; columns: the learned action's)\n%12s", "");
  for (int k = 0; k < api::kRobotGraspCount; ++k)
    std::printf("%11s", std::string(api::to_string(static_cast<api::RobotGrasp>(k))).c_str());
  std::printf("%11s\n", "none");
  for (int t = 0; t < api::kRobotGraspCount; ++t) {
    std::printf("%12s", std::string(api::to_string(static_cast<api::RobotGrasp>(t))).c_str());
    for (int k = 0; k <= api::kRobotGraspCount; ++k)
      std::printf("%11d", confusion[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)]);
    std::printf("\n");
  }
  const int found = grasps - missed;
  std::printf(
      "\nrobot grasp right: %d of %d true grasps (%.1f %%); of the %d with a learned action: %.1f "
      "%%; "
      "%d grasps had no learned action (spotting)\n",
      right, grasps, grasps > 0 ? 100.0 * right / grasps : 0.0, found,
      found > 0 ? 100.0 * right / found : 0.0, missed);
}

}  // namespace

int eval_session_grasps(const SessionGraspsOptions& o) {
  const std::string data = api::default_data_dir();
  const std::string grasp_file = o.grasps.empty() ? data + "/models/grasp.json" : o.grasps;
  const std::string spotter_file = o.spotter.empty() ? data + "/models/spotter.hmm" : o.spotter;
  const auto recognizer = learning::GraspRecognizer::load(grasp_file);
  auto spotter = learning::load_spotter(spotter_file);
  const learning::GestureNetwork network(std::move(spotter.primitives), spotter.network);
  std::printf(
      "session-grasps: %s through the session learner (spotter %s), %d demonstrations from seed "
      "%llu\n\n",
      grasp_file.c_str(), spotter_file.c_str(), o.demos,
      static_cast<unsigned long long>(o.first_seed));
  GraspTally tally;
  for (int d = 0; d < o.demos; ++d) {
    const std::uint64_t seed = o.first_seed + static_cast<std::uint64_t>(d);
    const std::string task = d % 2 == 0 ? "pour" : "table";
    const std::string line = tally.add(learn_demonstration(network, recognizer, o, seed, task));
    std::printf("seed %llu %-5s:%s\n", static_cast<unsigned long long>(seed), task.c_str(),
                line.c_str());
  }
  tally.print();
  return 0;
}

}  // namespace pbd::eval
