#pragma once

// Test support: the task model of one simulated pour demonstration (Ogawara
// et al. §6.1: the left hand holds the cup, the right hand pours the bottle
// into it), built as pbd-eval tasks builds its models: sim::pour_script
// performed by a simulated subject, the true gestures (no spotter: the
// model does not depend on the spotter's training), the rough model, the
// objects a simulated camera sees at each AP, the abstraction. Header-only;
// the including target links pbd::learning and pbd::sim.

#include <random>
#include <string>

#include "pbd/api/version.hpp"
#include "pbd/learning/tasks/abstraction.hpp"
#include "pbd/learning/tasks/rough_model.hpp"
#include "pbd/sim/devices/glove.hpp"
#include "pbd/sim/devices/task_script.hpp"

namespace pbd::test {

/// The pour model of demonstration `seed` (deterministic for a seed), with
/// id `id`. The script's object layout comes back in `script` when given.
inline api::TaskModel pour_model(std::uint64_t seed = 1, const std::string& id = "pour-demo",
                                 sim::TaskScript* script = nullptr) {
  const auto subjects = sim::make_glove_subjects(1, seed);
  sim::GloveSimulator simulator(seed + 1);
  std::mt19937_64 rng(seed + 2);
  const sim::TaskScript s = sim::pour_script(rng);
  if (script != nullptr) *script = s;
  const sim::TaskRecording rec = sim::perform(simulator, subjects.front(), s);
  std::vector<learning::SpottedGesture> truth;
  for (const auto& g : rec.glove.gestures)
    truth.push_back({g.hand, g.gesture, g.start_s, g.end_s, 0.0});
  learning::RoughModelOptions rough;
  rough.world_to_table = sim::world_to_table();
  api::Provenance prov{"demo-pour-" + std::to_string(seed),
                       std::chrono::system_clock::time_point(std::chrono::seconds(1700000000)),
                       "subject-0", std::string(api::kVersion)};
  api::TaskModel m = learning::build_rough_model(truth, rec.glove.samples, id, prov, rough);
  m.name = "pour";
  struct Camera : learning::DetailedAnalysis {
    explicit Camera(const sim::TaskRecording& r) : rec(r) {}
    std::optional<api::ObjectModel> analyse(const api::AttentionPoint& ap) override {
      return rec.seen_at(ap.stamp_s, ap.position);
    }
    const sim::TaskRecording& rec;
  } camera(rec);
  learning::attach_object_models(m, camera);
  learning::abstract_task(m);
  return m;
}

}  // namespace pbd::test
