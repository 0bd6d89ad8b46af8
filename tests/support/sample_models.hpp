#pragma once

// Test support: synthetic task models for store tests and benchmarks.
// Header-only; the including target links pbd::api.

#include <chrono>
#include <string>

#include "pbd/api/task_model.hpp"

namespace pbd::test {

/// Object labels the sample models use.
inline constexpr std::array<const char*, 5> kSampleLabels = {"cup", "plate", "rice", "orange",
                                                             "soda"};

/// A pick-and-place model number `n`: grasp then release of one object per
/// step, `steps` steps; symbols, hands and labels vary with n so that list
/// filters have something to select.
inline api::TaskModel sample_model(int n, int steps = 2, const std::string& id = "") {
  api::TaskModel m;
  m.id = id.empty() ? "model-" + std::to_string(n) : id;
  m.name = "sample task " + std::to_string(n % 7);
  m.provenance.demonstration_id = "demo-" + std::to_string(n);
  m.provenance.recorded_at =
      std::chrono::system_clock::time_point(std::chrono::seconds(1700000000 + n));
  m.provenance.subject = "subject-" + std::to_string(n % 4);
  m.provenance.software_version = "0.1.0";
  double t = 0.5;
  for (int s = 0; s < steps; ++s) {
    api::ObjectModel o;
    o.id = "obj" + std::to_string(s);
    o.label =
        kSampleLabels[static_cast<std::size_t>((n + s) % static_cast<int>(kSampleLabels.size()))];
    o.hue_histogram[static_cast<std::size_t>((n + s) % api::kHueBins)] = 1.0;
    o.dimensions = {0.08, 0.08, 0.1};
    m.objects.push_back(o);
    api::HandAction grasp;
    grasp.time_stamp.value = {t, t + 0.6};
    grasp.action_symbol.value =
        (n + s) % 3 == 0 ? api::ActionSymbol::kPrecisionGrasp : api::ActionSymbol::kPowerGrasp;
    grasp.hand.value = (n % 2 == 0) ? api::ActionHand::kRight : api::ActionHand::kLeft;
    grasp.position.value = {0.1 * s, -0.2, 0.05};
    grasp.object_model.value = o.id;
    api::HandAction release = grasp;
    release.time_stamp.value = {t + 2.0, t + 2.4};
    release.action_symbol.value =
        (n % 5 == 0 && s == 0) ? api::ActionSymbol::kPour : api::ActionSymbol::kRelease;
    release.position.value = {0.0, 0.1 * s, 0.05};
    m.actions.push_back(grasp);
    m.actions.push_back(release);
    t += 3.0;
  }
  return m;
}

}  // namespace pbd::test
