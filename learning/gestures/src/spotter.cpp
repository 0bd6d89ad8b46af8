#include "pbd/learning/gestures/spotter.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include <nlohmann/json.hpp>

#include "pbd/api/error.hpp"
#include "pbd/api/json_reader.hpp"

namespace pbd::learning {

std::vector<std::string> gesture_primitive_names(api::Gesture g) {
  switch (g) {
    case api::Gesture::kPowerGrasp:
      return {"cls", "sp"};
    case api::Gesture::kPrecisionGrasp:
      return {"prc", "sp"};
    case api::Gesture::kPour:
      return {"cls", "roll", "sp"};
    case api::Gesture::kHandOver:
      return {"prc", "forw", "sp"};
    case api::Gesture::kRelease:
      return {"opn", "sp"};
    case api::Gesture::kOkSign:
      return {"ok", "sp"};
  }
  return {};
}

GestureNetwork::GestureNetwork(std::vector<NamedHmm<DiagGmmEmission>> primitives,
                               const NetworkOptions& options)
    : primitives_(std::move(primitives)), internal_(left_right(1)) {
  std::map<std::string, int> index;
  for (std::size_t i = 0; i < primitives_.size(); ++i) {
    if (primitives_[i].model.emission.dims() != kGloveFeatureDims) {
      throw api::InputError(
          "primitives[" + std::to_string(i) + "]", primitives_[i].name,
          "needs " + std::to_string(kGloveFeatureDims) + "-dimensional emissions");
    }
    index[primitives_[i].name] = static_cast<int>(i);
  }
  const auto id = [&](const std::string& name) {
    auto it = index.find(name);
    if (it == index.end())
      throw api::InputError("primitives", name, "the gesture network needs this primitive");
    return it->second;
  };
  struct Spec {
    std::string name;
    bool is_gesture;
    api::Gesture gesture;
    std::vector<std::string> parts;
    double log_prior;
  };
  std::vector<Spec> specs;
  for (int g = 0; g < api::kGestureCount; ++g) {
    const auto ge = static_cast<api::Gesture>(g);
    specs.push_back({std::string(api::to_string(ge)), true, ge, gesture_primitive_names(ge),
                     options.gesture_log_prior});
  }
  specs.push_back({"gb", false, api::Gesture::kPowerGrasp, {"gb"}, options.garbage_log_prior});
  specs.push_back({"sil", false, api::Gesture::kPowerGrasp, {"sil"}, options.silence_log_prior});

  // Branch weights from the log priors, normalised.
  Eigen::VectorXd w(static_cast<Eigen::Index>(specs.size()));
  for (std::size_t b = 0; b < specs.size(); ++b)
    w(static_cast<Eigen::Index>(b)) = specs[b].log_prior;
  w = (w.array() - w.maxCoeff()).exp();
  w /= w.sum();

  std::vector<Composite> comps;
  int n = 0;
  for (const auto& s : specs) {
    std::vector<const Transitions*> parts;
    std::vector<int> ids;
    for (const auto& p : s.parts) {
      ids.push_back(id(p));
      parts.push_back(&primitives_[static_cast<std::size_t>(ids.back())].model.transitions);
    }
    comps.push_back(concatenate(parts, ids));
    n += comps.back().transitions.size();
  }
  Transitions internal;
  internal.initial = Eigen::VectorXd::Zero(n);
  internal.a = Eigen::MatrixXd::Zero(n, n);
  internal.exit = Eigen::VectorXd::Zero(n);
  int base = 0;
  for (std::size_t b = 0; b < specs.size(); ++b) {
    const Composite& c = comps[b];
    const int k = c.transitions.size();
    if (c.transitions.initial.tail(1)(0) > 0 || c.transitions.exit(0) > 0) {
      throw api::InputError("primitives", specs[b].name,
                            "a branch must not enter at its exit state (use >= 2 states)");
    }
    internal.a.block(base, base, k, k) = c.transitions.a;
    internal.initial.segment(base, k) = w(static_cast<Eigen::Index>(b)) * c.transitions.initial;
    internal.exit.segment(base, k) = c.transitions.exit;
    branches_.push_back({specs[b].name, specs[b].is_gesture, specs[b].gesture, base, k});
    for (int i = 0; i < k; ++i) {
      state_model_.push_back(c.model[static_cast<std::size_t>(i)]);
      state_model_state_.push_back(c.state[static_cast<std::size_t>(i)]);
      const auto seg = static_cast<std::size_t>(c.segment[static_cast<std::size_t>(i)]);
      const bool last_motion = specs[b].is_gesture && seg + 2 == specs[b].parts.size() &&
                               (i + 1 == k || c.segment[static_cast<std::size_t>(i) + 1] !=
                                                  c.segment[static_cast<std::size_t>(i)]);
      info_.push_back({static_cast<int>(b), c.transitions.initial(i) > 0, last_motion});
    }
    base += k;
  }
  internal_ = TransitionGraph(internal);
  internal_a_ = internal.a;
  model_states_.resize(primitives_.size());
  for (std::size_t j = 0; j < state_model_.size(); ++j) {
    model_states_[static_cast<std::size_t>(state_model_[j])].push_back(static_cast<int>(j));
  }
  const double end = std::exp(options.log_end);
  log_continue_ = std::log1p(-end);
  log_end_ = options.log_end;
  log_entry_ = internal.initial.unaryExpr([](double p) { return p > 0 ? std::log(p) : kLogZero; });
  log_exit_ = internal.exit.unaryExpr([](double p) { return p > 0 ? std::log(p) : kLogZero; });
  flat_ = internal;
  flat_.a += (1 - end) * internal.exit * internal.initial.transpose();
  flat_.exit = end * internal.exit;
  boundaries_ = options.boundaries;
  frame_.resize(kGloveFeatureDims, 1);
}

SpottedGesture GestureNetwork::report(api::Hand hand, int branch, double start_s, double end_s,
                                      double score) const {
  const api::Gesture g = branches_[static_cast<std::size_t>(branch)].gesture;
  const auto k = static_cast<std::size_t>(g);
  start_s += boundaries_.start_s[k];
  end_s = std::max(end_s + boundaries_.end_s[k], start_s);
  return {hand, g, start_s, end_s, score};
}

void GestureNetwork::frame_log_likelihoods(const GloveFeature& x, Eigen::VectorXd& out) const {
  out.resize(states());
  frame_.col(0) = x;
  // One evaluation per primitive, shared by its copies in several branches.
  for (std::size_t m = 0; m < primitives_.size(); ++m) {
    if (model_states_[m].empty()) continue;
    primitives_[m].model.emission.log_likelihoods(frame_, model_ll_);
    for (int j : model_states_[m])
      out(j) = model_ll_(0, state_model_state_[static_cast<std::size_t>(j)]);
  }
}

// ---------------------------------------------------------------- streaming

StreamingSpotter::StreamingSpotter(const GestureNetwork& network, api::Hand hand,
                                   int latency_frames)
    : net_(network), hand_(hand), latency_(latency_frames) {
  const auto n = static_cast<std::size_t>(net_.states());
  cur_.assign(n, {kLogZero, kLogZero, 0, -1});
  next_ = cur_;
  wlr_.reserve(kCompactAt * 2);
  remap_.reserve(kCompactAt * 2);
  chain_.reserve(kCompactAt * 2);
  ll_.resize(net_.states());
}

void StreamingSpotter::push(const GloveFeature& x, double stamp_s,
                            std::vector<SpottedGesture>& out) {
  if (!x.allFinite() || !std::isfinite(stamp_s) || (frames_ > 0 && stamp_s <= last_stamp_)) {
    ++rejected_;
    return;
  }
  last_stamp_ = stamp_s;
  net_.frame_log_likelihoods(x, ll_);
  const auto& info = net_.info();
  const auto& g = net_.internal();
  const auto& from = g.from();
  const auto& lp = g.log_prob();
  const int n = net_.states();

  // The loop node: the best branch exit of the previous frame.
  double loop = kLogZero;
  int loop_wlr = -1;
  if (frames_ == 0) {
    loop = 0;  // the stream starts in the loop
  } else {
    for (int i = 0; i < n; ++i) {
      const double v = cur_[static_cast<std::size_t>(i)].score + net_.log_exit()(i);
      if (v > loop) {
        loop = v;
        loop_wlr = cur_[static_cast<std::size_t>(i)].wlr;
      }
    }
    loop += net_.log_continue();
  }

  for (int j = 0; j < n; ++j) {
    Token best{kLogZero, kLogZero, 0, -1};
    int best_from = -1;
    for (int k = g.begin(j); k < g.begin(j + 1); ++k) {
      const int i = from[static_cast<std::size_t>(k)];
      const double v = cur_[static_cast<std::size_t>(i)].score + lp[static_cast<std::size_t>(k)];
      if (v > best.score) {
        best = cur_[static_cast<std::size_t>(i)];
        best.score = v;
        best_from = i;
      }
    }
    if (info[static_cast<std::size_t>(j)].entry) {
      const double v = loop + net_.log_entry()(j);
      if (v > best.score) {
        best = {v, loop, stamp_s, loop_wlr};
        best_from = -1;
      }
    }
    best.score += ll_(j);
    // Leaving a gesture's start posture: the gesture starts on this frame.
    if (best_from >= 0 && best_from != j && info[static_cast<std::size_t>(best_from)].entry &&
        net_.branches()[static_cast<std::size_t>(info[static_cast<std::size_t>(j)].branch)]
            .is_gesture) {
      best.entry_stamp = stamp_s;
    }
    // Reaching a gesture's end posture completes the gesture on this path:
    // record it now, so that the decision waits `latency_` frames after the
    // gesture, not after the still hand that follows it.
    if (info[static_cast<std::size_t>(j)].final_posture && best_from != j &&
        best.score > kLogZero) {
      wlr_.push_back({info[static_cast<std::size_t>(j)].branch, best.entry_stamp, stamp_s,
                      best.score - best.entry_score, static_cast<std::int64_t>(frames_), best.wlr});
      best.wlr = static_cast<int>(wlr_.size()) - 1;
    }
    next_[static_cast<std::size_t>(j)] = best;
  }
  std::swap(cur_, next_);
  ++frames_;

  int best_state = 0;
  for (int j = 1; j < n; ++j) {
    if (cur_[static_cast<std::size_t>(j)].score > cur_[static_cast<std::size_t>(best_state)].score)
      best_state = j;
  }
  decide(cur_[static_cast<std::size_t>(best_state)].wlr,
         static_cast<std::int64_t>(frames_) - 1 - latency_, out);
  if (wlr_.size() >= kCompactAt) compact();
}

void StreamingSpotter::finish(std::vector<SpottedGesture>& out) {
  if (frames_ == 0) return;
  double best = kLogZero;
  int head = -1;
  for (int i = 0; i < net_.states(); ++i) {
    const double v = cur_[static_cast<std::size_t>(i)].score + net_.log_exit()(i) + net_.log_end();
    if (v > best) {
      best = v;
      head = cur_[static_cast<std::size_t>(i)].wlr;
    }
  }
  if (best == kLogZero) return;
  decide(head, static_cast<std::int64_t>(frames_), out);
}

void StreamingSpotter::decide(int head, std::int64_t up_to_frame,
                              std::vector<SpottedGesture>& out) {
  if (up_to_frame <= decided_frame_) return;
  chain_.clear();
  for (int r = head; r >= 0 && wlr_[static_cast<std::size_t>(r)].end_frame > decided_frame_;
       r = wlr_[static_cast<std::size_t>(r)].prev) {
    if (wlr_[static_cast<std::size_t>(r)].end_frame <= up_to_frame) chain_.push_back(r);
  }
  for (auto it = chain_.rbegin(); it != chain_.rend(); ++it) {
    const Record& rec = wlr_[static_cast<std::size_t>(*it)];
    const auto& br = net_.branches()[static_cast<std::size_t>(rec.branch)];
    // A decision is final. A later best path may still hold a record of a
    // gesture already reported (the same gesture reaching its end posture a
    // few frames later, or a revised one over the same frames): the hand
    // does one gesture at a time, so one that overlaps a reported gesture
    // is not reported again.
    if (!br.is_gesture || rec.start_s <= last_reported_end_s_) continue;
    out.push_back(net_.report(hand_, rec.branch, rec.start_s, rec.end_s, rec.score));
    last_reported_end_s_ = rec.end_s;
  }
  decided_frame_ = up_to_frame;
}

void StreamingSpotter::compact() {
  // Keep the records still reachable from a live token and not yet decided;
  // older ones are cut from the chains.
  remap_.assign(wlr_.size(), -1);
  for (const Token& t : cur_) {
    for (int r = t.wlr; r >= 0 && remap_[static_cast<std::size_t>(r)] == -1;
         r = wlr_[static_cast<std::size_t>(r)].prev) {
      if (wlr_[static_cast<std::size_t>(r)].end_frame <= decided_frame_) break;
      remap_[static_cast<std::size_t>(r)] = -2;
    }
  }
  std::size_t k = 0;
  for (std::size_t i = 0; i < wlr_.size(); ++i) {
    if (remap_[i] != -2) continue;
    remap_[i] = static_cast<int>(k);
    wlr_[k++] = wlr_[i];
  }
  wlr_.resize(k);
  for (auto& rec : wlr_) rec.prev = rec.prev >= 0 ? remap_[static_cast<std::size_t>(rec.prev)] : -1;
  for (Token& t : cur_) t.wlr = t.wlr >= 0 ? remap_[static_cast<std::size_t>(t.wlr)] : -1;
}

// ---------------------------------------------------------------- offline

std::vector<SpottedGesture> spot_offline(const GestureNetwork& network, api::Hand hand,
                                         const std::vector<GloveFeature>& frames,
                                         const std::vector<double>& stamps) {
  if (frames.size() != stamps.size() || frames.empty()) {
    throw api::InputError("frames", std::to_string(frames.size()),
                          "need as many stamps as frames, and at least one");
  }
  const auto T = static_cast<Eigen::Index>(frames.size());
  Eigen::MatrixXd log_b(T, network.states());
  Eigen::VectorXd ll;
  for (Eigen::Index t = 0; t < T; ++t) {
    network.frame_log_likelihoods(frames[static_cast<std::size_t>(t)], ll);
    log_b.row(t) = ll.transpose();
  }
  const TransitionGraph graph(network.flat());
  Workspace ws;
  const ViterbiPath path = viterbi(graph, log_b, ws);
  std::vector<SpottedGesture> out;
  if (path.states.empty()) return out;
  const auto& info = network.info();
  // A step along a within-branch edge continues the segment; any other step
  // went through the loop (the two never join the same pair of states).
  const auto internal_edge = [&](int i, int j) { return network.internal_a()(i, j) > 0; };
  std::size_t seg_start = 0;
  for (std::size_t t = 1; t <= path.states.size(); ++t) {
    const bool boundary =
        t == path.states.size() || !internal_edge(path.states[t - 1], path.states[t]);
    if (!boundary) continue;
    const int b = info[static_cast<std::size_t>(path.states[seg_start])].branch;
    const auto& br = network.branches()[static_cast<std::size_t>(b)];
    if (br.is_gesture) {
      std::size_t begin = seg_start;
      while (begin + 1 < t && info[static_cast<std::size_t>(path.states[begin])].entry) ++begin;
      std::size_t end = t - 1;
      for (std::size_t k = seg_start; k < t; ++k) {
        if (info[static_cast<std::size_t>(path.states[k])].final_posture) {
          end = k;
          break;
        }
      }
      out.push_back(network.report(hand, b, stamps[begin], stamps[end], 0.0));
    }
    seg_start = t;
  }
  return out;
}

std::vector<TwoHandHandOver> combine_hand_overs(const std::vector<SpottedGesture>& gestures,
                                                double slack_s) {
  std::vector<TwoHandHandOver> out;
  for (const auto& give : gestures) {
    if (give.gesture != api::Gesture::kHandOver) continue;
    for (const auto& take : gestures) {
      if (take.hand == give.hand || take.gesture != api::Gesture::kPrecisionGrasp) continue;
      if (take.start_s <= give.end_s + slack_s && take.end_s >= give.start_s - slack_s) {
        out.push_back({give.hand, give.start_s, std::max(give.end_s, take.end_s)});
        break;
      }
    }
  }
  return out;
}

std::vector<std::pair<std::size_t, std::size_t>> match_gestures(
    const std::vector<SpottedGesture>& truth, const std::vector<SpottedGesture>& spotted) {
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  std::vector<bool> used(spotted.size(), false);
  for (std::size_t t = 0; t < truth.size(); ++t) {
    const auto& want = truth[t];
    for (std::size_t i = 0; i < spotted.size(); ++i) {
      const auto& d = spotted[i];
      if (!used[i] && d.hand == want.hand && d.gesture == want.gesture && d.start_s <= want.end_s &&
          d.end_s >= want.start_s) {
        used[i] = true;
        pairs.emplace_back(t, i);
        break;
      }
    }
  }
  return pairs;
}

BoundaryCorrection fit_boundary_correction(const std::vector<SpottedGesture>& truth,
                                           const std::vector<SpottedGesture>& spotted) {
  std::array<std::vector<double>, api::kGestureCount> starts, ends;
  for (const auto& [t, i] : match_gestures(truth, spotted)) {
    const auto k = static_cast<std::size_t>(truth[t].gesture);
    starts[k].push_back(truth[t].start_s - spotted[i].start_s);
    ends[k].push_back(truth[t].end_s - spotted[i].end_s);
  }
  const auto median = [](std::vector<double>& v) {
    if (v.empty()) return 0.0;
    const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
  };
  BoundaryCorrection c;
  for (std::size_t k = 0; k < starts.size(); ++k) {
    c.start_s[k] = median(starts[k]);
    c.end_s[k] = median(ends[k]);
  }
  return c;
}

namespace {

nlohmann::json network_json(const NetworkOptions& o) {
  return {{"gesture_log_prior", o.gesture_log_prior},
          {"garbage_log_prior", o.garbage_log_prior},
          {"silence_log_prior", o.silence_log_prior},
          {"log_end", o.log_end},
          {"boundaries", {{"start_s", o.boundaries.start_s}, {"end_s", o.boundaries.end_s}}}};
}

// Every member may be left out (the defaults of NetworkOptions), but the
// boundary shifts come as a pair: one per gesture each.
NetworkOptions read_network(const api::JsonReader& in) {
  in.object();
  NetworkOptions o;
  o.gesture_log_prior = in.number_or("gesture_log_prior", o.gesture_log_prior);
  o.garbage_log_prior = in.number_or("garbage_log_prior", o.garbage_log_prior);
  o.silence_log_prior = in.number_or("silence_log_prior", o.silence_log_prior);
  o.log_end = in.number_or("log_end", o.log_end);
  if (const auto b = in.find("boundaries")) {
    const auto shifts = [&](const char* key, std::array<double, api::kGestureCount>& out) {
      const auto v = b->at(key).numbers(out.size());
      std::copy(v.begin(), v.end(), out.begin());
    };
    shifts("start_s", o.boundaries.start_s);
    shifts("end_s", o.boundaries.end_s);
  }
  return o;
}

}  // namespace

void save_spotter(const std::filesystem::path& path, const SpotterModel& model) {
  save_models(path, model.primitives, nlohmann::json{{"network", network_json(model.network)}});
}

SpotterModel load_spotter(const std::filesystem::path& path) {
  nlohmann::json extra;
  SpotterModel m;
  m.primitives = load_gmm_models(path, &extra);
  try {
    if (const auto network = api::JsonReader(extra).find("network"))
      m.network = read_network(*network);
  } catch (const api::InputError& e) {
    throw ModelFormatError(e.field(), e.value(), e.reason());
  }
  return m;
}

}  // namespace pbd::learning
