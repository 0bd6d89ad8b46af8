#include "pbd/learning/behaviour/behaviour.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <sstream>

namespace pbd::learning {
namespace {

struct StepState {
  std::vector<int> touching;
  DofAnalysis dof;
  friend bool operator==(const StepState&, const StepState&) = default;
};

void check_input(const ContactDemonstration& demo) {
  const auto& s = demo.stamps_s;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!std::isfinite(s[i]) || (i > 0 && !(s[i] > s[i - 1]))) {
      std::ostringstream v;
      v << s[i];
      throw BehaviourInputError(demo.moved.id, static_cast<int>(i), "stamp_s", v.str(),
                                "stamps must increase");
    }
  }
  const auto count = [&](const ObjectTrack& o) {
    if (o.poses.size() != s.size()) {
      throw BehaviourInputError(o.id, static_cast<int>(std::min(o.poses.size(), s.size())), "poses",
                                std::to_string(o.poses.size()) + " poses",
                                "expected one pose per stamp (" + std::to_string(s.size()) + ")");
    }
  };
  count(demo.moved);
  for (const auto& e : demo.environment) count(e);
}

Eigen::Vector3d contact_centre(const ContactDemonstration& demo, const ContactState& st) {
  if (st.contacts.empty()) {
    return demo.moved.poses[static_cast<std::size_t>(st.first_step)] * demo.moved.shape.centroid();
  }
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& k : st.contacts) c += k.point;
  return c / static_cast<double>(st.contacts.size());
}

// The centre of the contacts of `st` that a movement along `dir` runs into
// (a normal against it: the contact that stops it), or of all of them when
// none does (a slide reaches a contact that guides it).
Eigen::Vector3d reached_centre(const ContactDemonstration& demo, const ContactState& st,
                               const Eigen::Vector3d& dir) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  int n = 0;
  for (const auto& k : st.contacts) {
    if (std::any_of(k.normals.begin(), k.normals.end(),
                    [&](const Eigen::Vector3d& v) { return v.dot(dir) < -0.5; })) {
      c += k.point;
      ++n;
    }
  }
  return n > 0 ? Eigen::Vector3d(c / n) : contact_centre(demo, st);
}

std::string environment_name(const ContactDemonstration& demo, const ContactState& before,
                             const ContactState& after) {
  // The parts touched after and not before; if none is new, all touched after.
  std::vector<int> fresh;
  std::set_difference(after.touching.begin(), after.touching.end(), before.touching.begin(),
                      before.touching.end(), std::back_inserter(fresh));
  if (fresh.empty()) fresh = after.touching;
  std::vector<std::string> names;
  for (const int i : fresh) {
    const auto& o = demo.environment[static_cast<std::size_t>(i)];
    const std::string& id = o.model.empty() ? o.id : o.model;
    if (std::find(names.begin(), names.end(), id) == names.end()) names.push_back(id);
  }
  std::string name;
  for (const auto& id : names) name += (name.empty() ? "" : ",") + id;
  return name;
}

// Mean pose of a fixed object, if every pose is close to it.
bool static_mean(const ObjectTrack& o, double max_m, double max_rad, Eigen::Isometry3d& mean) {
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector4d q = Eigen::Vector4d::Zero();
  const Eigen::Quaterniond q0(o.poses.front().linear());
  for (const auto& p : o.poses) {
    t += p.translation();
    Eigen::Quaterniond qi(p.linear());
    if (qi.dot(q0) < 0) qi.coeffs() = -qi.coeffs();
    q += qi.coeffs();
  }
  const double n = static_cast<double>(o.poses.size());
  mean = Eigen::Isometry3d::Identity();
  mean.translation() = t / n;
  mean.linear() = Eigen::Quaterniond(q.normalized()).toRotationMatrix();
  const Eigen::Quaterniond qm(mean.linear());
  for (const auto& p : o.poses) {
    if ((p.translation() - mean.translation()).norm() > max_m) return false;
    if (qm.angularDistance(Eigen::Quaterniond(p.linear())) > max_rad) return false;
  }
  return true;
}

bool is_maintaining(DofClass c) { return c == DofClass::kMaintaining; }
bool is_detaching(DofClass c) { return regular(c) == DofClass::kDetaching; }

}  // namespace

std::optional<api::SubSkillKind> assign_sub_skill(const DofAnalysis& before,
                                                  const DofAnalysis& after, bool rotational,
                                                  int axis) {
  const auto i = static_cast<std::size_t>(axis);
  const DofClass from = rotational ? before.rotation.at(i) : before.translation.at(i);
  const DofClass to = rotational ? after.rotation.at(i) : after.translation.at(i);
  if (!is_maintaining(from)) return std::nullopt;
  if (is_detaching(to)) {
    return rotational ? api::SubSkillKind::kMakeContactRotation
                      : api::SubSkillKind::kMakeContactTranslation;
  }
  if (to != DofClass::kSingularMaintaining) return std::nullopt;
  const int dt = after.restricted_translation() - before.restricted_translation();
  const int dr = after.restricted_rotation() - before.restricted_rotation();
  bool translation = !rotational;
  if (dt > 0 && dr <= 0) translation = true;
  if (dr > 0 && dt <= 0) translation = false;
  return translation ? api::SubSkillKind::kSlideTranslation : api::SubSkillKind::kSlideRotation;
}

BehaviourAnalysis analyse_behaviour(const ContactDemonstration& input,
                                    const BehaviourOptions& options) {
  check_input(input);
  for (const auto& o : input.environment) {
    for (std::size_t t = 0; t < o.poses.size(); ++t) {
      if (!o.poses[t].matrix().allFinite()) {
        throw BehaviourInputError(o.id, static_cast<int>(t), "pose", "NaN", "pose is not finite");
      }
    }
  }
  std::optional<ContactDemonstration> averaged;
  if (options.average_static_environment) {
    averaged = input;
    for (auto& o : averaged->environment) {
      Eigen::Isometry3d mean;
      if (!o.poses.empty() && static_mean(o, 5 * options.contact.distance_m, 0.05, mean)) {
        std::fill(o.poses.begin(), o.poses.end(), mean);
      }
    }
  }
  const ContactDemonstration& demo = averaged ? *averaged : input;
  BehaviourAnalysis out;
  const int n = static_cast<int>(demo.stamps_s.size());
  if (n == 0) return out;
  // 1. Per step: contacts, touching parts, DOF classes; run-length states.
  DofOptions dof = options.dof;
  std::vector<ContactState> runs;
  StepState prev;
  for (int t = 0; t < n; ++t) {
    auto contacts = find_contacts(demo, t, options.contact);
    StepState s;
    for (const auto& c : contacts) s.touching.push_back(c.environment);
    std::sort(s.touching.begin(), s.touching.end());
    s.touching.erase(std::unique(s.touching.begin(), s.touching.end()), s.touching.end());
    s.dof = analyse_dof(contacts, dof);
    if (runs.empty() || !(s == prev)) {
      runs.push_back({t, t, s.touching, std::move(contacts), s.dof});
    } else {
      runs.back().last_step = t;
    }
    prev = std::move(s);
  }
  // 2. Passing states join the state before; equal neighbours merge.
  for (auto& r : runs) {
    const int len = r.last_step - r.first_step + 1;
    if (!out.states.empty() && len < options.min_state_steps) {
      out.states.back().last_step = r.last_step;
      continue;
    }
    if (!out.states.empty() && out.states.back().touching == r.touching &&
        out.states.back().dof == r.dof) {
      out.states.back().last_step = r.last_step;
      continue;
    }
    out.states.push_back(std::move(r));
  }
  // Contacts at the middle of each state (the first step may be a passing one).
  for (auto& st : out.states) {
    const int mid = (st.first_step + st.last_step) / 2;
    st.contacts = find_contacts(demo, mid, options.contact);
  }
  // 3. Sub-skills at each state change.
  const double radius = demo.moved.shape.radius();
  for (std::size_t k = 1; k < out.states.size(); ++k) {
    const ContactState& a = out.states[k - 1];
    const ContactState& b = out.states[k];
    const Eigen::Isometry3d& ta = demo.moved.poses[static_cast<std::size_t>(a.first_step)];
    const Eigen::Isometry3d& tb = demo.moved.poses[static_cast<std::size_t>(b.first_step)];
    const Eigen::Vector3d c = contact_centre(demo, a);
    const Eigen::Vector3d moved = tb * (ta.inverse() * c) - c;
    const Eigen::AngleAxisd turn(tb.linear() * ta.linear().transpose());
    const bool rotational = std::abs(turn.angle()) * radius > moved.norm();
    const Eigen::Vector3d motion = rotational ? Eigen::Vector3d(turn.axis() * turn.angle()) : moved;
    Eigen::Index axis = 0;
    motion.cwiseAbs().maxCoeff(&axis);
    const auto i = static_cast<std::size_t>(axis);
    const auto kind = assign_sub_skill(a.dof, b.dof, rotational, static_cast<int>(i));
    if (!kind) continue;
    api::SubSkill s;
    s.kind = *kind;
    const bool rot_skill = s.kind == api::SubSkillKind::kMakeContactRotation ||
                           s.kind == api::SubSkillKind::kSlideRotation;
    const Eigen::Vector3d m = rot_skill ? Eigen::Vector3d(turn.axis() * turn.angle()) : moved;
    m.cwiseAbs().maxCoeff(&axis);  // a slide whose kind the restricted DOF chose
    s.direction = Eigen::Vector3d::Unit(axis) * (m[axis] >= 0 ? 1.0 : -1.0);
    s.distance = std::abs(m[axis]);
    s.axis_point = rot_skill ? c : reached_centre(demo, b, s.direction);
    s.start_s = demo.stamps_s[static_cast<std::size_t>(a.first_step)];
    s.stop_s = demo.stamps_s[static_cast<std::size_t>(b.first_step)];
    s.moved_object = demo.moved.model.empty() ? demo.moved.id : demo.moved.model;
    s.environment_object = environment_name(demo, a, b);
    out.model.sub_skills.push_back(std::move(s));
  }
  return out;
}

namespace {

// One hold of an object: from the action that took it to its release.
struct Hold {
  std::string object;
  double start_s = 0, stop_s = 0;
  int release = -1;
};

std::vector<Hold> holds(const api::TaskModel& task) {
  std::vector<Hold> out;
  std::map<api::Hand, std::size_t> open;  // hand -> index into out of the hold it has
  const auto holder = [&](const std::string& obj) -> std::optional<api::Hand> {
    for (const auto& [h, k] : open)
      if (out[k].object == obj) return h;
    return std::nullopt;
  };
  for (std::size_t i = 0; i < task.actions.size(); ++i) {
    const api::HandAction& a = task.actions[i];
    const api::Hand hand =
        a.hand.value == api::ActionHand::kLeft ? api::Hand::kLeft : api::Hand::kRight;
    const std::optional<std::string>& obj = a.object_model.value;
    const api::ActionSymbol sym = a.action_symbol.value;
    if (sym == api::ActionSymbol::kRelease) {
      std::optional<api::Hand> h = obj ? holder(*obj) : std::optional<api::Hand>();
      if (!obj && open.count(hand)) h = hand;
      if (!h) continue;
      Hold& hold = out[open.at(*h)];
      hold.stop_s = a.time_stamp.value.stop_s;
      hold.release = static_cast<int>(i);
      open.erase(*h);
      continue;
    }
    // A grasp takes its object; a pour or hand-over takes it if no hand has it.
    if (!obj) continue;
    std::optional<api::Hand> h = holder(*obj);
    if (!h) {
      if (open.count(hand)) continue;  // that hand is busy: the model is inconsistent here
      out.push_back({*obj, a.time_stamp.value.start_s, 0, -1});
      open[hand] = out.size() - 1;
      h = hand;
    }
    if (sym == api::ActionSymbol::kHandOver) {
      const api::Hand to = *h == api::Hand::kLeft ? api::Hand::kRight : api::Hand::kLeft;
      if (!open.count(to)) {
        open[to] = open.at(*h);
        open.erase(*h);
      }
    }
  }
  std::erase_if(out, [](const Hold& h) { return h.release < 0; });
  return out;
}

}  // namespace

std::optional<int> refined_action(const api::TaskModel& task, const api::SubSkill& s,
                                  double slack_s) {
  for (const Hold& h : holds(task)) {
    if (h.object == s.moved_object && s.start_s >= h.start_s - slack_s &&
        s.stop_s <= h.stop_s + slack_s) {
      return h.release;
    }
  }
  return std::nullopt;
}

int attach_behaviour(api::TaskModel& task, api::BehaviourModel behaviour, double slack_s) {
  int refined = 0;
  for (auto& s : behaviour.sub_skills) {
    s.action_index = refined_action(task, s, slack_s);
    if (s.action_index) ++refined;
  }
  task.behaviour = std::move(behaviour);
  return refined;
}

}  // namespace pbd::learning
