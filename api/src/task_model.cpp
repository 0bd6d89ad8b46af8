#include "pbd/api/task_model.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <sstream>

#include "pbd/api/error.hpp"

namespace pbd::api {

namespace {

template <std::size_t N>
std::optional<std::size_t> index_of(const std::array<std::string_view, N>& names,
                                    std::string_view s) {
  for (std::size_t i = 0; i < N; ++i) {
    if (names[i] == s) return i;
  }
  return std::nullopt;
}

constexpr std::array<std::string_view, kActionSymbolCount> kSymbolNames = {
    "power_grasp", "precision_grasp", "release", "pour", "hand_over"};
constexpr std::array<std::string_view, 3> kActionHandNames = {"left", "right", "both"};
constexpr std::array<std::string_view, kAttributeKindCount> kAttributeNames = {
    "time_stamp", "action_symbol", "hand", "position", "object_model"};
constexpr std::array<std::string_view, 3> kAttentionNames = {"before_grasp", "segment_start",
                                                             "segment_end"};
constexpr std::array<std::string_view, kRelationKindCount> kRelationNames = {
    "centre", "behind", "in_front_of", "left_of", "right_of", "on", "into"};
constexpr std::array<std::string_view, 3> kStepNames = {"move", "pour", "hand_over"};
constexpr std::array<std::string_view, kSubSkillKindCount> kSubSkillNames = {
    "make_contact_translation", "make_contact_rotation", "slide_translation", "slide_rotation"};

template <class E, std::size_t N>
std::optional<E> parse_enum(const std::array<std::string_view, N>& names, std::string_view s) {
  const auto i = index_of(names, s);
  if (!i) return std::nullopt;
  return static_cast<E>(*i);
}

}  // namespace

std::string_view to_string(ActionSymbol s) noexcept {
  return kSymbolNames[static_cast<std::size_t>(s)];
}
std::optional<ActionSymbol> action_symbol_from_string(std::string_view s) noexcept {
  return parse_enum<ActionSymbol>(kSymbolNames, s);
}
std::optional<ActionSymbol> action_symbol_for(Gesture g) noexcept {
  switch (g) {
    case Gesture::kPowerGrasp:
      return ActionSymbol::kPowerGrasp;
    case Gesture::kPrecisionGrasp:
      return ActionSymbol::kPrecisionGrasp;
    case Gesture::kPour:
      return ActionSymbol::kPour;
    case Gesture::kHandOver:
      return ActionSymbol::kHandOver;
    case Gesture::kRelease:
      return ActionSymbol::kRelease;
    case Gesture::kOkSign:
      return std::nullopt;
  }
  return std::nullopt;
}
bool is_grasp(ActionSymbol s) noexcept {
  return s == ActionSymbol::kPowerGrasp || s == ActionSymbol::kPrecisionGrasp;
}

std::string_view to_string(ActionHand h) noexcept {
  return kActionHandNames[static_cast<std::size_t>(h)];
}
std::optional<ActionHand> action_hand_from_string(std::string_view s) noexcept {
  return parse_enum<ActionHand>(kActionHandNames, s);
}
ActionHand action_hand(Hand h) noexcept {
  return h == Hand::kLeft ? ActionHand::kLeft : ActionHand::kRight;
}
bool involves(ActionHand a, Hand h) noexcept {
  return a == ActionHand::kBoth || a == action_hand(h);
}

std::string_view to_string(AttributeKind k) noexcept {
  return kAttributeNames[static_cast<std::size_t>(k)];
}

int HandAction::priority(AttributeKind k) const noexcept {
  switch (k) {
    case AttributeKind::kTimeStamp:
      return time_stamp.priority;
    case AttributeKind::kActionSymbol:
      return action_symbol.priority;
    case AttributeKind::kHand:
      return hand.priority;
    case AttributeKind::kPosition:
      return position.priority;
    case AttributeKind::kObjectModel:
      return object_model.priority;
  }
  return 0;
}

void HandAction::set_priority(AttributeKind k, int p) {
  if (p < kMinPriority || p > kMaxPriority) {
    throw InputError("priority", std::to_string(p),
                     "priority of " + std::string(to_string(k)) + " must be in [" +
                         std::to_string(kMinPriority) + ", " + std::to_string(kMaxPriority) + "]");
  }
  switch (k) {
    case AttributeKind::kTimeStamp:
      time_stamp.priority = p;
      break;
    case AttributeKind::kActionSymbol:
      action_symbol.priority = p;
      break;
    case AttributeKind::kHand:
      hand.priority = p;
      break;
    case AttributeKind::kPosition:
      position.priority = p;
      break;
    case AttributeKind::kObjectModel:
      object_model.priority = p;
      break;
  }
}

std::array<AttributeKind, kAttributeKindCount> HandAction::drop_order() const noexcept {
  std::array<AttributeKind, kAttributeKindCount> order = {
      AttributeKind::kTimeStamp, AttributeKind::kPosition, AttributeKind::kHand,
      AttributeKind::kObjectModel, AttributeKind::kActionSymbol};
  std::stable_sort(order.begin(), order.end(),
                   [this](AttributeKind a, AttributeKind b) { return priority(a) < priority(b); });
  return order;
}

std::string_view to_string(AttentionKind k) noexcept {
  return kAttentionNames[static_cast<std::size_t>(k)];
}
std::optional<AttentionKind> attention_kind_from_string(std::string_view s) noexcept {
  return parse_enum<AttentionKind>(kAttentionNames, s);
}

std::string_view to_string(RelationKind k) noexcept {
  return kRelationNames[static_cast<std::size_t>(k)];
}
std::optional<RelationKind> relation_kind_from_string(std::string_view s) noexcept {
  return parse_enum<RelationKind>(kRelationNames, s);
}

std::string_view to_string(StepKind k) noexcept { return kStepNames[static_cast<std::size_t>(k)]; }
std::optional<StepKind> step_kind_from_string(std::string_view s) noexcept {
  return parse_enum<StepKind>(kStepNames, s);
}

std::string_view to_string(SubSkillKind k) noexcept {
  return kSubSkillNames[static_cast<std::size_t>(k)];
}
std::optional<SubSkillKind> sub_skill_kind_from_string(std::string_view s) noexcept {
  return parse_enum<SubSkillKind>(kSubSkillNames, s);
}

std::string_view to_string(GuardStop s) noexcept {
  return s == GuardStop::kContact ? "contact" : "state_change";
}

std::vector<GuardedMove> guarded_moves(const BehaviourModel& model, double travel_margin,
                                       double min_travel) {
  std::vector<GuardedMove> out;
  for (std::size_t i = 0; i < model.sub_skills.size(); ++i) {
    const auto& s = model.sub_skills[i];
    if (!s.direction.allFinite() || std::abs(s.direction.norm() - 1) > 1e-6) {
      std::ostringstream v;
      v << s.direction.transpose();
      throw InputError("sub_skills[" + std::to_string(i) + "].direction", v.str(),
                       "expected a unit vector");
    }
    GuardedMove g;
    g.rotation =
        s.kind == SubSkillKind::kMakeContactRotation || s.kind == SubSkillKind::kSlideRotation;
    g.direction = s.direction;
    g.axis_point = s.axis_point;
    g.stop = (s.kind == SubSkillKind::kSlideTranslation || s.kind == SubSkillKind::kSlideRotation)
                 ? GuardStop::kStateChange
                 : GuardStop::kContact;
    g.max_travel = std::max(min_travel, s.distance * travel_margin);
    g.moved_object = s.moved_object;
    g.environment_object = s.environment_object;
    g.sub_skill = static_cast<int>(i);
    out.push_back(std::move(g));
  }
  return out;
}

const ObjectModel* TaskModel::find_object(std::string_view object_id) const noexcept {
  for (const auto& o : objects) {
    if (o.id == object_id) return &o;
  }
  return nullptr;
}

std::string format_utc(std::chrono::system_clock::time_point t) {
  using namespace std::chrono;
  const auto ms = floor<milliseconds>(t);
  const auto secs = floor<seconds>(ms);
  const auto frac = (ms - secs).count();
  const std::time_t tt = system_clock::to_time_t(secs);
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                static_cast<int>(frac));
  return buf;
}

std::chrono::system_clock::time_point parse_utc(const std::string& text, const std::string& field) {
  const auto bad = [&](const std::string& why) {
    return InputError(field, text,
                      "expected an ISO 8601 time such as 2024-05-01T12:00:00Z: " + why);
  };
  std::size_t pos = 0;
  const auto digits = [&](int n) {
    if (pos + static_cast<std::size_t>(n) > text.size()) throw bad("too short");
    int v = 0;
    for (int i = 0; i < n; ++i, ++pos) {
      if (!std::isdigit(static_cast<unsigned char>(text[pos])))
        throw bad("digit expected at " + std::to_string(pos));
      v = v * 10 + (text[pos] - '0');
    }
    return v;
  };
  const auto expect = [&](char c) {
    if (pos >= text.size() || text[pos] != c)
      throw bad(std::string("'") + c + "' expected at " + std::to_string(pos));
    ++pos;
  };
  std::tm tm{};
  tm.tm_year = digits(4) - 1900;
  expect('-');
  tm.tm_mon = digits(2) - 1;
  expect('-');
  tm.tm_mday = digits(2);
  if (pos < text.size() && (text[pos] == 'T' || text[pos] == 't' || text[pos] == ' ')) {
    ++pos;
  } else {
    throw bad("'T' expected at " + std::to_string(pos));
  }
  tm.tm_hour = digits(2);
  expect(':');
  tm.tm_min = digits(2);
  expect(':');
  tm.tm_sec = digits(2);
  if (tm.tm_mon < 0 || tm.tm_mon > 11 || tm.tm_mday < 1 || tm.tm_mday > 31 || tm.tm_hour > 23 ||
      tm.tm_min > 59 || tm.tm_sec > 60) {
    throw bad("a field is out of range");
  }
  long long micros = 0;
  if (pos < text.size() && text[pos] == '.') {
    ++pos;
    int n = 0;
    while (pos < text.size() && std::isdigit(static_cast<unsigned char>(text[pos]))) {
      if (n < 6) micros = micros * 10 + (text[pos] - '0');
      ++n;
      ++pos;
    }
    if (n == 0) throw bad("digits expected after '.'");
    for (int i = n; i < 6; ++i) micros *= 10;
  }
  long offset_s = 0;
  if (pos < text.size() && (text[pos] == 'Z' || text[pos] == 'z')) {
    ++pos;
  } else if (pos < text.size() && (text[pos] == '+' || text[pos] == '-')) {
    const int sign = text[pos] == '+' ? 1 : -1;
    ++pos;
    const int hh = digits(2);
    expect(':');
    const int mm = digits(2);
    offset_s = sign * (hh * 3600L + mm * 60L);
  } else {
    throw bad("time zone ('Z' or +HH:MM) expected");
  }
  if (pos != text.size()) throw bad("trailing text");
  const std::time_t secs = timegm(&tm);
  return std::chrono::system_clock::time_point(std::chrono::seconds(secs - offset_s)) +
         std::chrono::microseconds(micros);
}

}  // namespace pbd::api
