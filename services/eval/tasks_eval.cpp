#include "tasks_eval.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <utility>
#include <vector>

#include "pbd/api/version.hpp"
#include "pbd/learning/tasks/abstraction.hpp"
#include "pbd/learning/tasks/merge.hpp"
#include "pbd/sim/devices/task_script.hpp"

namespace pbd::eval {

namespace {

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

/// Scores per task (0 table setting, 1 pour), from spotted and from true
/// gestures, single demonstrations and a subject's merged.
struct TaskScores {
  std::array<TaskScore, 2> spotted, oracle, merged_spotted, merged_oracle;
  std::array<std::string, 2> example;  ///< the first demonstration of each task, in words
};

/// The spotter: from o.models, else trained as for gestures, the training
/// subjects performing the scripted tasks too.
learning::GestureNetwork task_spotter(const TasksEvalOptions& o,
                                      const std::vector<sim::GloveSubject>& subjects,
                                      sim::GloveSimulator& simulator) {
  if (!o.models.empty()) {
    auto m = learning::load_spotter(o.models);
    return learning::GestureNetwork(std::move(m.primitives), m.network);
  }
  const int total = static_cast<int>(subjects.size());
  std::vector<sim::GloveRecording> scripted;
  std::mt19937_64 script_rng(o.spotter.seed + 4);
  for (int s = kGloveHeldOut; s < total; ++s) {
    for (int r = 0; r < o.task_reps; ++r) {
      for (int task = 0; task < 2; ++task) {
        const auto script =
            task == 0 ? sim::table_setting_script(script_rng) : sim::pour_script(script_rng);
        scripted.push_back(
            sim::perform(simulator, subjects[static_cast<std::size_t>(s)], script).glove);
      }
    }
  }
  TrainedSpotter trained = train_spotter(o.spotter, subjects, simulator, std::move(scripted));
  return learning::GestureNetwork(std::move(trained.primitives), trained.network);
}

/// Held-out subject `s`'s demonstration of `script` in words: the task
/// learned from spotted gestures, its actions spotted and true, the script.
std::string describe_example(int s, const sim::TaskScript& script,
                             const api::TaskModel& from_spotter, const api::TaskModel& from_truth) {
  const auto actions = [](const api::TaskModel& m) {
    // Appended piece by piece: GCC 12 sees a false -Wrestrict overlap in
    // the one-expression concatenation once this lambda is inlined here.
    std::string a;
    for (const auto& act : m.actions) {
      a += ' ';
      a += api::to_string(act.hand.value);
      a += ':';
      a += api::to_string(act.action_symbol.value);
    }
    return a;
  };
  std::string ex =
      "held-out subject " + std::to_string(s) + ", " + script.name + ", from spotted gestures:\n";
  for (const auto& line : learning::describe(from_spotter)) ex += "  " + line + "\n";
  ex += "  spotted:" + actions(from_spotter) + "\n  true:   " + actions(from_truth) + "\n";
  ex += "  script:";
  for (const auto& e : script.expected) {
    ex += " " + e.object + " " + std::string(api::to_string(e.relation)) +
          (e.reference.empty() ? "" : " " + e.reference) + ";";
  }
  ex += "\n";
  return ex;
}

/// What learning the held-out subjects' demonstrations uses.
struct HeldOutLearning {
  const learning::GestureNetwork& net;
  sim::GloveSimulator& simulator;  ///< the held-out subjects' own
  std::mt19937_64& rng;            ///< scripts and table layouts
  const learning::RoughModelOptions& rough;
  int latency;
  int demos;
};

/// Held-out subject `s`'s demonstrations of `task` (0 table setting, 1
/// pour), each learned from spotted and from true gestures, scored.
void learn_task(const HeldOutLearning& h, const sim::GloveSubject& subject, int s, int task,
                TaskScores& scores) {
  const auto t = static_cast<std::size_t>(task);
  std::vector<api::TaskModel> from_spotter, from_truth;
  sim::TaskScript last_script;
  // One table layout per subject, demonstrated `demos` times (from other start places).
  std::array<api::RelationKind, 4> sides = {
      api::RelationKind::kBehind, api::RelationKind::kInFrontOf, api::RelationKind::kLeftOf,
      api::RelationKind::kRightOf};
  std::shuffle(sides.begin(), sides.end(), h.rng);
  for (int d = 0; d < h.demos; ++d) {
    const auto script =
        task == 0 ? sim::table_setting_script(h.rng, sides) : sim::pour_script(h.rng);
    last_script = script;
    const auto rec = sim::perform(h.simulator, subject, script);
    const std::string demo_id = "subject-" + std::to_string(s) + "-" +
                                (task == 0 ? "table" : "pour") + "-" + std::to_string(d);
    api::Provenance prov{demo_id, std::chrono::system_clock::now(), "subject-" + std::to_string(s),
                         api::kVersion};
    const auto truth = truth_of(rec.glove);
    double decode_s = 0;
    std::uint64_t frames = 0;
    for (int path = 0; path < 2; ++path) {
      const auto gestures = path == 0 ? spot(h.net, rec.glove, h.latency, decode_s, frames) : truth;
      auto m = learning::build_rough_model(gestures, rec.glove.samples, demo_id, prov, h.rough);
      SimulatedAnalysis analysis(rec);
      learning::attach_object_models(m, analysis);
      learning::abstract_task(m);
      (path == 0 ? scores.spotted : scores.oracle)[t].add_task(m, rec);
      (path == 0 ? from_spotter : from_truth).push_back(std::move(m));
    }
    if (scores.example[t].empty())
      scores.example[t] = describe_example(s, script, from_spotter.back(), from_truth.back());
  }
  // The subject's demonstrations of one task merged, against its truth
  // (the same steps in every demonstration).
  if (h.demos >= 2) {
    const auto mm = learning::merge_demonstrations(from_spotter, "merged");
    scores.merged_spotted[t].add_steps(mm, last_script);
    scores.merged_oracle[t].add_steps(learning::merge_demonstrations(from_truth, "merged"),
                                      last_script);
  }
}

void print_task_scores(const TasksEvalOptions& o, const TaskScores& scores) {
  const int total = kGloveHeldOut + o.spotter.train_subjects;
  std::printf(
      "task models: spotter trained on subjects %d-%d (seed %llu; with %d scripted demonstrations "
      "of each "
      "task each); held-out subjects 0-%d, %d demonstrations of each task each; objects from a "
      "simulated "
      "camera at each AP\n\n",
      kGloveHeldOut, total - 1, static_cast<unsigned long long>(o.spotter.seed),
      o.models.empty() ? o.task_reps : 0, kGloveHeldOut - 1, o.demos);
  const char* names[2] = {"table setting (Table I)", "pour (6.1)"};
  for (int t = 0; t < 2; ++t) {
    scores.spotted[static_cast<std::size_t>(t)].print(
        (std::string(names[t]) + ", spotted gestures").c_str());
    scores.oracle[static_cast<std::size_t>(t)].print(
        (std::string(names[t]) + ", true gestures").c_str());
  }
  if (o.demos >= 2) {
    for (int t = 0; t < 2; ++t) {
      scores.merged_spotted[static_cast<std::size_t>(t)].print(
          (std::string(names[t]) + ", merged, spotted").c_str());
      scores.merged_oracle[static_cast<std::size_t>(t)].print(
          (std::string(names[t]) + ", merged, true").c_str());
    }
  }
  std::printf("\n%s\n%s", scores.example[0].c_str(), scores.example[1].c_str());
}

}  // namespace

int eval_tasks(const TasksEvalOptions& o) {
  // As for gestures: held-out subjects 0..kGloveHeldOut-1 with their own simulator.
  const int total = kGloveHeldOut + o.spotter.train_subjects;
  const auto subjects = sim::make_glove_subjects(total, o.spotter.seed);
  sim::GloveSimulator simulator(o.spotter.seed + 1), held_out_simulator(o.spotter.seed + 3);
  const learning::GestureNetwork net = task_spotter(o, subjects, simulator);
  learning::RoughModelOptions rough;
  rough.world_to_table = sim::world_to_table();
  rough.min_pour_turn_rad = o.min_pour_turn_rad;
  std::mt19937_64 rng(o.spotter.seed + 2);
  const HeldOutLearning held_out{net, held_out_simulator, rng, rough, o.spotter.latency, o.demos};
  TaskScores scores;
  for (int s = 0; s < kGloveHeldOut; ++s) {
    for (int task = 0; task < 2; ++task)
      learn_task(held_out, subjects[static_cast<std::size_t>(s)], s, task, scores);
  }
  print_task_scores(o, scores);
  return 0;
}

}  // namespace pbd::eval
