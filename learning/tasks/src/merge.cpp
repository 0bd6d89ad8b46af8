#include "pbd/learning/tasks/merge.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "pbd/api/error.hpp"
#include "pbd/api/model_json.hpp"
#include "pbd/api/version.hpp"
#include "pbd/learning/tasks/abstraction.hpp"

namespace pbd::learning {

using api::HandAction;
using api::TaskModel;

namespace {

constexpr double kNoMatch = -std::numeric_limits<double>::infinity();

double first_start(const TaskModel& m) {
  return m.actions.empty() ? 0.0 : m.actions.front().time_stamp.value.start_s;
}

std::string label(const TaskModel& m, const HandAction& a) {
  if (!a.object_model.value) return "";
  const auto* o = m.find_object(*a.object_model.value);
  return o != nullptr ? o->label : "";
}

// Similarity of two actions in (0, 2]; kNoMatch for different symbols.
double similarity(const TaskModel& ma, const HandAction& a, const TaskModel& mb,
                  const HandAction& b, const MergeOptions& o) {
  if (a.action_symbol.value != b.action_symbol.value) return kNoMatch;
  double s = 2.0;
  if (a.hand.value != b.hand.value) s -= 0.5;
  if (label(ma, a) != label(mb, b)) s -= 0.5;
  const double dt = (a.time_stamp.value.start_s - first_start(ma)) -
                    (b.time_stamp.value.start_s - first_start(mb));
  s -= 0.5 * std::min(1.0, std::abs(dt) / o.time_scale_s);
  s -= 0.5 * std::min(1.0, (a.position.value - b.position.value).norm() / o.position_scale_m);
  return s;
}

// Needleman-Wunsch with zero gap cost: for each action of `a`, the index
// of its partner in `b` or -1; and the total score.
std::pair<std::vector<int>, double> align(const TaskModel& a, const TaskModel& b,
                                          const MergeOptions& o) {
  const std::size_t n = a.actions.size(), m = b.actions.size();
  std::vector<std::vector<double>> score(n + 1, std::vector<double>(m + 1, 0.0));
  for (std::size_t i = 1; i <= n; ++i) {
    for (std::size_t j = 1; j <= m; ++j) {
      const double s = similarity(a, a.actions[i - 1], b, b.actions[j - 1], o);
      double best = std::max(score[i - 1][j], score[i][j - 1]);
      if (s != kNoMatch) best = std::max(best, score[i - 1][j - 1] + s);
      score[i][j] = best;
    }
  }
  std::vector<int> partner(n, -1);
  std::size_t i = n, j = m;
  while (i > 0 && j > 0) {
    const double s = similarity(a, a.actions[i - 1], b, b.actions[j - 1], o);
    if (s != kNoMatch && score[i][j] == score[i - 1][j - 1] + s) {
      partner[i - 1] = static_cast<int>(j - 1);
      --i;
      --j;
    } else if (score[i][j] == score[i - 1][j]) {
      --i;
    } else {
      --j;
    }
  }
  return {partner, score[n][m]};
}

template <class T>
T majority(const std::vector<T>& values, const T& tie) {
  std::map<T, int> counts;
  for (const auto& v : values) ++counts[v];
  T best = tie;
  int n = counts.count(tie) ? counts[tie] : 0;
  for (const auto& [v, c] : counts) {
    if (c > n) {
      best = v;
      n = c;
    }
  }
  return best;
}

// One consensus action: the (demonstration, action) pairs it stands for.
struct Candidate {
  std::vector<std::pair<int, int>> members;
  double order = 0;  // mean relative start, for sorting
};

}  // namespace

TaskModel merge_demonstrations(const std::vector<TaskModel>& demos, const std::string& id,
                               const MergeOptions& o, MergeReport* report) {
  const int n = static_cast<int>(demos.size());
  if (n < 2)
    throw api::InputError("demonstrations", std::to_string(n),
                          "need at least two demonstrations to merge");
  if (o.min_support < 1 || o.min_support > n) {
    throw api::InputError("min_support", std::to_string(o.min_support),
                          "expected 1.." + std::to_string(n));
  }
  // The medoid: the demonstration most similar to all others.
  int pivot = 0;
  double best = -1;
  for (int p = 0; p < n; ++p) {
    double total = 0;
    for (int q = 0; q < n; ++q) {
      if (q != p)
        total +=
            align(demos[static_cast<std::size_t>(p)], demos[static_cast<std::size_t>(q)], o).second;
    }
    if (total > best) {
      best = total;
      pivot = p;
    }
  }
  const TaskModel& pm = demos[static_cast<std::size_t>(pivot)];
  std::vector<Candidate> cands(pm.actions.size());
  for (std::size_t k = 0; k < pm.actions.size(); ++k)
    cands[k].members.emplace_back(pivot, static_cast<int>(k));
  // Actions of other demonstrations with no partner in the pivot, by the
  // pivot slot they fall in (the index of the next matched pivot action) and symbol.
  std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> extras;
  for (int q = 0; q < n; ++q) {
    if (q == pivot) continue;
    const TaskModel& qm = demos[static_cast<std::size_t>(q)];
    const auto partner = align(pm, qm, o).first;
    std::vector<int> pivot_of(qm.actions.size(), -1);
    for (std::size_t k = 0; k < partner.size(); ++k) {
      if (partner[k] >= 0) {
        cands[k].members.emplace_back(q, partner[k]);
        pivot_of[static_cast<std::size_t>(partner[k])] = static_cast<int>(k);
      }
    }
    for (std::size_t j = 0; j < qm.actions.size(); ++j) {
      if (pivot_of[j] >= 0) continue;
      int slot = static_cast<int>(pm.actions.size());
      for (std::size_t jj = j + 1; jj < qm.actions.size(); ++jj) {
        if (pivot_of[jj] >= 0) {
          slot = pivot_of[jj];
          break;
        }
      }
      extras[{slot, static_cast<int>(qm.actions[j].action_symbol.value)}].emplace_back(
          q, static_cast<int>(j));
    }
  }
  for (const auto& [key, members] : extras) {
    Candidate c;
    std::vector<bool> used(static_cast<std::size_t>(n), false);
    for (const auto& [q, j] : members) {
      if (used[static_cast<std::size_t>(q)]) continue;  // one action per demonstration
      used[static_cast<std::size_t>(q)] = true;
      c.members.emplace_back(q, j);
    }
    cands.push_back(c);
  }
  // Keep the consistent ones.
  MergeReport rep;
  rep.pivot = pivot;
  rep.matched.assign(static_cast<std::size_t>(n), 0);
  std::vector<Candidate> kept;
  for (auto& c : cands) {
    if (static_cast<int>(c.members.size()) < o.min_support) {
      ++rep.dropped;
      continue;
    }
    double sum = 0;
    for (const auto& [q, j] : c.members) {
      const auto& m = demos[static_cast<std::size_t>(q)];
      sum += m.actions[static_cast<std::size_t>(j)].time_stamp.value.start_s - first_start(m);
      ++rep.matched[static_cast<std::size_t>(q)];
    }
    c.order = sum / static_cast<double>(c.members.size());
    kept.push_back(c);
  }
  std::stable_sort(kept.begin(), kept.end(),
                   [](const Candidate& a, const Candidate& b) { return a.order < b.order; });

  TaskModel out;
  out.id = id;
  out.name = pm.name;
  std::string demo_ids;
  for (const auto& d : demos) {
    out.merged_from.push_back(d.provenance);
    demo_ids += (demo_ids.empty() ? "" : "+") + d.provenance.demonstration_id;
    out.provenance.recorded_at = std::max(out.provenance.recorded_at, d.provenance.recorded_at);
  }
  out.provenance.demonstration_id = "merged:" + demo_ids;
  out.provenance.subject = pm.provenance.subject;
  out.provenance.software_version = api::kVersion;

  // Merged objects, one per label.
  std::map<std::string, std::string> object_for_label;
  const auto object_id = [&](const std::string& lbl, const TaskModel& src,
                             const std::string& src_id) {
    if (lbl.empty()) return std::optional<std::string>();
    if (const auto it = object_for_label.find(lbl); it != object_for_label.end())
      return std::optional(it->second);
    api::ObjectModel obj = *src.find_object(src_id);
    std::string oid = obj.id;
    for (int k = 0; out.find_object(oid) != nullptr; ++k) oid = obj.id + "-" + std::to_string(k);
    obj.id = oid;
    out.objects.push_back(obj);
    object_for_label[lbl] = oid;
    return std::optional(oid);
  };

  for (const auto& c : kept) {
    const auto& [q0, j0] = c.members.front();
    const TaskModel& m0 = demos[static_cast<std::size_t>(q0)];
    HandAction a =
        m0.actions[static_cast<std::size_t>(j0)];  // priorities and symbol from the first member
    const double k = static_cast<double>(c.members.size());
    std::vector<api::ActionHand> hands;
    std::vector<std::string> labels, targets;
    std::vector<int> robot, human;
    Eigen::Vector3d mean_p = Eigen::Vector3d::Zero(), sq_p = Eigen::Vector3d::Zero();
    double mean_t = 0, sq_t = 0, mean_d = 0, sq_d = 0;
    for (const auto& [q, j] : c.members) {
      const TaskModel& m = demos[static_cast<std::size_t>(q)];
      const auto& x = m.actions[static_cast<std::size_t>(j)];
      hands.push_back(x.hand.value);
      labels.push_back(label(m, x));
      if (x.target_object) {
        const auto* t = m.find_object(*x.target_object);
        if (t != nullptr) targets.push_back(t->label);
      }
      if (x.robot_grasp) robot.push_back(static_cast<int>(*x.robot_grasp));
      if (x.human_grasp) human.push_back(static_cast<int>(*x.human_grasp));
      const Eigen::Vector3d p = x.position.value;
      mean_p += p;
      sq_p += p.cwiseProduct(p);
      const double t = x.time_stamp.value.start_s - first_start(m);
      const double d = x.time_stamp.value.stop_s - x.time_stamp.value.start_s;
      mean_t += t;
      sq_t += t * t;
      mean_d += d;
      sq_d += d * d;
    }
    mean_p /= k;
    mean_t /= k;
    mean_d /= k;
    const auto sd = [&](double sq, double mean) {
      return std::sqrt(std::max(0.0, sq / k - mean * mean));
    };
    a.hand.value = majority(hands, a.hand.value);
    a.time_stamp.value = {mean_t, mean_t + mean_d};
    a.position.value = mean_p;
    const std::string lbl = majority(labels, std::string());
    a.object_model.value.reset();
    a.target_object.reset();
    for (const auto& [q, j] : c.members) {
      const TaskModel& m = demos[static_cast<std::size_t>(q)];
      const auto& x = m.actions[static_cast<std::size_t>(j)];
      if (!lbl.empty() && label(m, x) == lbl) {
        a.object_model.value = object_id(lbl, m, *x.object_model.value);
        break;
      }
    }
    if (!targets.empty()) {
      const std::string tl = majority(targets, std::string());
      for (const auto& [q, j] : c.members) {
        const TaskModel& m = demos[static_cast<std::size_t>(q)];
        const auto& x = m.actions[static_cast<std::size_t>(j)];
        if (x.target_object && m.find_object(*x.target_object)->label == tl) {
          a.target_object = object_id(tl, m, *x.target_object);
          break;
        }
      }
    }
    a.robot_grasp.reset();
    if (!robot.empty())
      a.robot_grasp = static_cast<api::RobotGrasp>(majority(robot, robot.front()));
    a.human_grasp.reset();
    if (!human.empty())
      a.human_grasp = static_cast<api::HumanGrasp>(majority(human, human.front()));
    api::ActionSpread s;
    s.support = static_cast<int>(c.members.size());
    s.demonstrations = n;
    s.start_sd_s = sd(sq_t, mean_t);
    s.duration_sd_s = sd(sq_d, mean_d);
    for (int ax = 0; ax < 3; ++ax) s.position_sd_m(ax) = sd(sq_p(ax), mean_p(ax));
    s.hand_agreement =
        static_cast<double>(std::count(hands.begin(), hands.end(), a.hand.value)) / k;
    s.object_agreement =
        lbl.empty() ? 1.0 : static_cast<double>(std::count(labels.begin(), labels.end(), lbl)) / k;
    a.spread = s;
    out.actions.push_back(a);
  }
  rep.kept = static_cast<int>(out.actions.size());
  abstract_task(out);
  api::validate(out);
  if (report != nullptr) *report = rep;
  return out;
}

}  // namespace pbd::learning
