#include "pbd/learning/tasks/rough_model.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "pbd/api/error.hpp"
#include "pbd/learning/gestures/glove_features.hpp"

namespace pbd::learning {

using api::ActionHand;
using api::ActionSymbol;
using api::AttentionKind;
using api::AttentionPoint;
using api::Hand;
using api::HandAction;

bool takes_object(ActionSymbol s) noexcept {
  return s == ActionSymbol::kPowerGrasp || s == ActionSymbol::kPrecisionGrasp ||
         s == ActionSymbol::kPour || s == ActionSymbol::kHandOver;
}

Eigen::Vector3d hand_position_at(const std::vector<api::GloveSample>& samples, double t) {
  if (samples.empty()) throw api::InputError("samples", "empty", "no glove samples for the hand");
  if (t <= samples.front().stamp_s) return samples.front().position;
  if (t >= samples.back().stamp_s) return samples.back().position;
  const auto it =
      std::lower_bound(samples.begin(), samples.end(), t,
                       [](const api::GloveSample& s, double v) { return s.stamp_s < v; });
  const auto& b = *it;
  const auto& a = *(it - 1);
  const double span = b.stamp_s - a.stamp_s;
  const double u = span > 0 ? (t - a.stamp_s) / span : 0.0;
  return a.position + u * (b.position - a.position);
}

namespace {

// Where the hand closed, opened or poured: at the end of the gesture, table frame.
Eigen::Vector3d gesture_position(const SpottedGesture& g,
                                 const std::vector<api::GloveSample>& stream,
                                 const RoughModelOptions& options) {
  return options.world_to_table * hand_position_at(stream, std::max(g.start_s, g.end_s));
}

}  // namespace

std::optional<AttentionPoint> before_grasp_attention(const SpottedGesture& g,
                                                     const std::vector<api::GloveSample>& stream,
                                                     const RoughModelOptions& options) {
  const auto symbol = api::action_symbol_for(g.gesture);
  if (!symbol || !takes_object(*symbol)) return std::nullopt;
  // Look where the hand will close, a moment before it gets there.
  return AttentionPoint{AttentionKind::kBeforeGrasp, g.start_s - options.grasp_lead_s,
                        gesture_position(g, stream, options), g.hand, -1};
}

double forearm_turn(const std::vector<api::GloveSample>& stream, double start_s, double end_s) {
  const auto first =
      std::lower_bound(stream.begin(), stream.end(), start_s,
                       [](const api::GloveSample& s, double v) { return s.stamp_s < v; });
  if (first == stream.end() || first->stamp_s > end_s) return 0.0;
  const Eigen::Matrix3d r0t = glove_rotation(first->euler).transpose();
  double turn = 0;
  for (auto it = first; it != stream.end() && it->stamp_s <= end_s; ++it) {
    // The relative rotation's angle about y, as a rotation about y alone.
    const Eigen::Matrix3d r = r0t * glove_rotation(it->euler);
    turn = std::max(turn, std::abs(std::atan2(r(0, 2), r(2, 2))));
  }
  return turn;
}

api::TaskModel build_rough_model(const std::vector<SpottedGesture>& gestures,
                                 const std::array<std::vector<api::GloveSample>, 2>& samples,
                                 const std::string& id, const api::Provenance& provenance,
                                 const RoughModelOptions& options) {
  api::TaskModel m;
  m.id = id;
  m.name = id;
  m.provenance = provenance;
  const auto hand_overs = combine_hand_overs(gestures, options.hand_over_slack_s);
  struct Built {
    HandAction action;
    Hand hand;  // the hand that performed the gesture (the giver of a two-hand hand-over)
    std::optional<AttentionPoint> before_grasp;
  };
  std::vector<Built> built;
  for (const auto& spotted : gestures) {
    SpottedGesture g = spotted;
    const auto& stream = samples[static_cast<std::size_t>(g.hand)];
    if (stream.empty()) {
      throw api::InputError("samples", std::string(api::to_string(g.hand)),
                            "a gesture of this hand was spotted but its glove stream is empty");
    }
    if (g.gesture == api::Gesture::kPour && options.min_pour_turn_rad > 0 &&
        forearm_turn(stream, g.start_s, g.end_s) < options.min_pour_turn_rad) {
      g.gesture = api::Gesture::kPowerGrasp;
    }
    const auto symbol = api::action_symbol_for(g.gesture);
    if (!symbol) continue;
    HandAction a;
    a.time_stamp.value = {g.start_s, std::max(g.start_s, g.end_s)};
    a.action_symbol.value = *symbol;
    a.hand.value = api::action_hand(g.hand);
    if (*symbol == ActionSymbol::kHandOver) {
      for (const auto& ho : hand_overs) {
        if (ho.giver == g.hand && ho.start_s <= g.end_s + options.hand_over_slack_s &&
            ho.end_s >= g.start_s) {
          a.hand.value = ActionHand::kBoth;
        }
      }
    }
    a.position.value = gesture_position(g, stream, options);
    built.push_back({a, g.hand, before_grasp_attention(g, stream, options)});
  }
  std::stable_sort(built.begin(), built.end(), [](const Built& x, const Built& y) {
    return x.action.time_stamp.value.start_s < y.action.time_stamp.value.start_s;
  });
  for (std::size_t i = 0; i < built.size(); ++i) {
    const auto& [a, hand, before_grasp] = built[i];
    m.actions.push_back(a);
    const int index = static_cast<int>(i);
    const auto& stream = samples[static_cast<std::size_t>(hand)];
    const auto& t = a.time_stamp.value;
    if (before_grasp) {
      m.attention_points.push_back(*before_grasp);
      m.attention_points.back().action_index = index;
    } else {
      m.attention_points.push_back({AttentionKind::kSegmentStart, t.start_s,
                                    options.world_to_table * hand_position_at(stream, t.start_s),
                                    hand, index});
    }
    m.attention_points.push_back(
        {AttentionKind::kSegmentEnd, t.stop_s, a.position.value, hand, index});
  }
  std::stable_sort(
      m.attention_points.begin(), m.attention_points.end(),
      [](const AttentionPoint& x, const AttentionPoint& y) { return x.stamp_s < y.stamp_s; });
  return m;
}

std::vector<Hand> acting_hands(const api::TaskModel& model) {
  std::vector<Hand> out;
  out.reserve(model.actions.size());
  for (const auto& a : model.actions)
    out.push_back(a.hand.value == ActionHand::kLeft ? Hand::kLeft : Hand::kRight);
  for (const auto& ap : model.attention_points) {
    const auto i = static_cast<std::size_t>(ap.action_index);
    if (i < out.size() && model.actions[i].hand.value == ActionHand::kBoth) out[i] = ap.hand;
  }
  return out;
}

std::string attach_object_model(api::TaskModel& model, int action_index, api::ObjectModel object,
                                const std::optional<std::string>& reuse_id) {
  if (action_index < 0 || action_index >= static_cast<int>(model.actions.size())) {
    throw api::InputError(
        "action_index", std::to_string(action_index),
        "no such action (the model has " + std::to_string(model.actions.size()) + ")");
  }
  std::string id;
  if (reuse_id && model.find_object(*reuse_id) != nullptr) {
    id = *reuse_id;
  } else {
    for (int k = static_cast<int>(model.objects.size());; ++k) {
      id = "obj" + std::to_string(k);
      if (model.find_object(id) == nullptr) break;
    }
    object.id = id;
    model.objects.push_back(std::move(object));
  }
  model.actions[static_cast<std::size_t>(action_index)].object_model.value = id;
  return id;
}

AttachReport attach_object_models(api::TaskModel& model, DetailedAnalysis& analysis,
                                  double same_place_m) {
  AttachReport report;
  // The acting hand of each action and its before-grasp AP.
  const std::size_t n = model.actions.size();
  const std::vector<Hand> acting = acting_hands(model);
  std::vector<const AttentionPoint*> grasp_ap(n, nullptr);
  for (const auto& ap : model.attention_points) {
    const auto i = static_cast<std::size_t>(ap.action_index);
    if (i < n && ap.kind == AttentionKind::kBeforeGrasp) grasp_ap[i] = &ap;
  }
  std::array<std::optional<std::string>, 2> held;
  std::map<std::string, Eigen::Vector3d> released_at;
  // A hand-over in progress: the giver's hand and when it ends.
  std::optional<std::pair<Hand, double>> hand_over;
  for (std::size_t i = 0; i < n; ++i) {
    auto& a = model.actions[i];
    const Hand h = acting[i];
    auto& mine = held[static_cast<std::size_t>(h)];
    const auto& other = held[1 - static_cast<std::size_t>(h)];
    const ActionSymbol s = a.action_symbol.value;
    if (takes_object(s)) {
      const bool taking_over = s == ActionSymbol::kPrecisionGrasp && hand_over &&
                               hand_over->first != h && other &&
                               a.time_stamp.value.start_s <= hand_over->second;
      if (mine) {
        a.object_model.value = mine;  // already holds it (e.g. a pour after a grasp)
        ++report.propagated;
      } else if (taking_over) {
        a.object_model.value = other;
        mine = other;
        ++report.propagated;
      } else if (grasp_ap[i] != nullptr) {
        ++report.analysed;
        if (auto object = analysis.analyse(*grasp_ap[i])) {
          ++report.recognised;
          std::optional<std::string> reuse;
          for (const auto& [oid, where] : released_at) {
            const auto* known = model.find_object(oid);
            if (known != nullptr && known->label == object->label &&
                (where - grasp_ap[i]->position).head<2>().norm() <= same_place_m) {
              reuse = oid;
            }
          }
          mine = attach_object_model(model, static_cast<int>(i), std::move(*object), reuse);
        }
      }
      if (s == ActionSymbol::kPour && other) model.actions[i].target_object = other;
      if (s == ActionSymbol::kHandOver && model.actions[i].hand.value == ActionHand::kBoth) {
        hand_over = std::make_pair(h, model.actions[i].time_stamp.value.stop_s + 1.0);
      }
    } else if (mine) {
      auto& act = model.actions[i];
      act.object_model.value = mine;
      ++report.propagated;
      if (s == ActionSymbol::kRelease) {
        // A giver letting go after the taker took it places nothing.
        if (!(other && *other == *mine)) released_at[*mine] = act.position.value;
        mine.reset();
      }
    }
  }
  return report;
}

}  // namespace pbd::learning
