#include "pbd/sim/devices/task_script.hpp"

#include "pbd/api/error.hpp"

#include <algorithm>
#include <array>

namespace pbd::sim {

using api::ActionSymbol;
using api::Gesture;
using api::Hand;
using api::RelationKind;
using api::StepKind;

Eigen::Isometry3d world_to_table() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = -kTableCentreInWorld;
  return t;
}

namespace {

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// A grasp of object `o` by hand `h` and its release at `place`.
void move(TaskScript& s, Hand h, Gesture grasp, int o, const Eigen::Vector3d& place) {
  s.steps.push_back({h, grasp, o, Eigen::Vector3d::Zero()});
  s.steps.push_back({h, Gesture::kRelease, o, place});
}

Hand hand_for(const Eigen::Vector3d& start) { return start.x() < 0 ? Hand::kLeft : Hand::kRight; }

}  // namespace

TaskScript table_setting_script(std::mt19937_64& rng,
                                const std::optional<std::array<RelationKind, 4>>& fixed_sides) {
  TaskScript s;
  s.name = "table setting";
  // Table I's objects; dimensions in m, hue bins of their colours.
  s.objects = {{"plate", {}, {0.24, 0.24, 0.02}, 0},
               {"cup", {}, {0.08, 0.08, 0.1}, 6},
               {"rice", {}, {0.12, 0.06, 0.18}, 1},
               {"orange", {}, {0.08, 0.08, 0.08}, 2},
               {"soda", {}, {0.066, 0.066, 0.12}, 11}};
  // Start places along the front edge, apart from each other, in random order.
  std::array<double, 5> xs = {-0.4, -0.2, 0.0, 0.2, 0.4};
  std::shuffle(xs.begin(), xs.end(), rng);
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    s.objects[i].position = {xs[i] + uniform(rng, -0.03, 0.03), uniform(rng, -0.3, -0.22), 0.0};
  }
  const Eigen::Vector3d centre(uniform(rng, -0.02, 0.02), uniform(rng, -0.02, 0.02), 0.0);
  move(s, hand_for(s.objects[0].position), Gesture::kPowerGrasp, 0, centre);
  s.expected.push_back(
      {StepKind::kMove, "plate", RelationKind::kCentre, "", ActionSymbol::kPowerGrasp});
  // Each other object beside the plate, in a side not taken yet where possible.
  std::array<RelationKind, 4> sides = {RelationKind::kBehind, RelationKind::kInFrontOf,
                                       RelationKind::kLeftOf, RelationKind::kRightOf};
  std::shuffle(sides.begin(), sides.end(), rng);
  if (fixed_sides) sides = *fixed_sides;
  for (int o = 1; o < 5; ++o) {
    const RelationKind side = sides[static_cast<std::size_t>(o - 1)];
    const double d = uniform(rng, 0.2, 0.28);
    const double across = uniform(rng, -0.05, 0.05);
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    switch (side) {
      case RelationKind::kBehind:
        offset = {across, d, 0};
        break;
      case RelationKind::kInFrontOf:
        offset = {across, -d + 0.05, 0};
        break;
      case RelationKind::kLeftOf:
        offset = {-d, across, 0};
        break;
      default:
        offset = {d, across, 0};
        break;
    }
    const Gesture g = s.objects[static_cast<std::size_t>(o)].label == "cup"
                          ? Gesture::kPrecisionGrasp
                          : Gesture::kPowerGrasp;
    move(s, hand_for(s.objects[static_cast<std::size_t>(o)].position), g, o, centre + offset);
    s.expected.push_back({StepKind::kMove, s.objects[static_cast<std::size_t>(o)].label, side,
                          "plate",
                          g == Gesture::kPrecisionGrasp ? ActionSymbol::kPrecisionGrasp
                                                        : ActionSymbol::kPowerGrasp});
  }
  return s;
}

TaskScript pour_script(std::mt19937_64& rng) {
  TaskScript s;
  s.name = "pour";
  s.objects = {
      {"cup", {uniform(rng, -0.3, -0.15), uniform(rng, -0.15, 0.1), 0.0}, {0.08, 0.08, 0.1}, 6},
      {"bottle", {uniform(rng, 0.15, 0.3), uniform(rng, -0.15, 0.1), 0.0}, {0.07, 0.07, 0.25}, 4}};
  s.steps.push_back({Hand::kLeft, Gesture::kPowerGrasp, 0, Eigen::Vector3d::Zero()});
  s.steps.push_back({Hand::kRight, Gesture::kPour, 1, Eigen::Vector3d::Zero()});
  const Eigen::Vector3d bottle_back =
      s.objects[1].position + Eigen::Vector3d(uniform(rng, -0.05, 0.05), 0.05, 0);
  const Eigen::Vector3d cup_back =
      s.objects[0].position + Eigen::Vector3d(uniform(rng, -0.05, 0.05), 0.05, 0);
  s.steps.push_back({Hand::kRight, Gesture::kRelease, 1, bottle_back});
  s.steps.push_back({Hand::kLeft, Gesture::kRelease, 0, cup_back});
  // The cup is taken first: it is the reference; the bottle is poured into it.
  s.expected.push_back(
      {StepKind::kMove, "cup", RelationKind::kCentre, "", ActionSymbol::kPowerGrasp});
  s.expected.push_back(
      {StepKind::kPour, "bottle", RelationKind::kInto, "cup", ActionSymbol::kPowerGrasp});
  return s;
}

TaskScript repeated(const TaskScript& script, int times) {
  if (times < 1) throw api::InputError("times", std::to_string(times), "expected at least 1");
  TaskScript out = script;
  if (times > 1) out.name = script.name + " x" + std::to_string(times);
  for (int k = 1; k < times; ++k) {
    out.steps.insert(out.steps.end(), script.steps.begin(), script.steps.end());
    out.expected.insert(out.expected.end(), script.expected.begin(), script.expected.end());
  }
  return out;
}

int steps_as_expected(const api::TaskModel& m, const TaskScript& script) {
  const auto label = [&](const std::string& id) {
    const auto* o = m.find_object(id);
    return o != nullptr ? o->label : std::string();
  };
  int ok = 0;
  std::vector<bool> used(m.steps.size(), false);
  for (const auto& e : script.expected) {
    for (std::size_t i = 0; i < m.steps.size(); ++i) {
      const auto& s = m.steps[i];
      if (used[i] || s.kind != e.kind || label(s.object) != e.object) continue;
      used[i] = true;
      ok += s.relation.kind == e.relation &&
            label(s.relation.reference.value_or("")) == e.reference && s.grasp_symbol == e.grasp;
      break;
    }
  }
  return ok;
}

std::optional<api::ObjectModel> TaskRecording::seen_at(double stamp_s,
                                                       const Eigen::Vector3d& position,
                                                       double radius_m) const {
  int best = -1;
  double best_d = radius_m;
  for (std::size_t o = 0; o < objects.size(); ++o) {
    std::optional<Eigen::Vector3d> at;
    for (const auto& st : objects[o]) {
      if (st.from_s <= stamp_s) at = st.position;
    }
    if (!at) continue;
    const double d = (*at - position).head<2>().norm();
    if (d <= best_d) {
      best_d = d;
      best = static_cast<int>(o);
    }
  }
  if (best < 0) return std::nullopt;
  const auto& so = script.objects[static_cast<std::size_t>(best)];
  api::ObjectModel m;
  m.label = so.label;
  m.dimensions = so.dimensions;
  m.hue_histogram[static_cast<std::size_t>(so.hue_bin % api::kHueBins)] = 1.0;
  return m;
}

TaskRecording perform(GloveSimulator& simulator, const GloveSubject& subject,
                      const TaskScript& script) {
  TaskRecording rec;
  rec.script = script;
  rec.objects.resize(script.objects.size());
  std::vector<Eigen::Vector3d> where;
  for (std::size_t o = 0; o < script.objects.size(); ++o) {
    where.push_back(script.objects[o].position);
    rec.objects[o].push_back({0.0, script.objects[o].position});
  }
  std::vector<ScriptedGesture> gestures;
  for (const auto& step : script.steps) {
    const Eigen::Vector3d at = step.gesture == Gesture::kRelease
                                   ? step.place
                                   : where[static_cast<std::size_t>(step.object)];
    // The hand's sensor sits kGripHeight above the object's base, a little
    // to the side the hand comes from (demonstrator's side, -y).
    gestures.push_back({step.hand,
                        kTableCentreInWorld + at + Eigen::Vector3d(0, -0.02, kGripHeight),
                        step.gesture});
    if (step.gesture == Gesture::kRelease)
      where[static_cast<std::size_t>(step.object)] = step.place;
  }
  std::vector<ScriptedTiming> timings;
  rec.glove = simulator.scripted(subject, gestures, &timings);
  for (std::size_t i = 0; i < script.steps.size(); ++i) {
    const auto& step = script.steps[i];
    if (step.object < 0) continue;
    auto& track = rec.objects[static_cast<std::size_t>(step.object)];
    if (step.gesture == Gesture::kRelease) {
      track.push_back({timings[i].start_s, step.place});  // down on the table as the hand opens
    } else {
      track.push_back({timings[i].end_s, std::nullopt});  // lifted once the hand has closed
    }
  }
  return rec;
}

}  // namespace pbd::sim
