#include "pbd/learning/grasps/grasp.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>
#include <set>

#include "pbd/api/error.hpp"

namespace pbd::learning {

namespace {

void check_finite(const Eigen::Vector3d& v, const char* field) {
  if (!v.allFinite()) throw api::InputError(field, "non-finite", "tracker values must be finite");
}

}  // namespace

Eigen::Matrix<double, 9, 1> fingertip_features(const api::TrackerSample& s) {
  check_finite(s.reference_position, "reference_position");
  check_finite(s.reference_euler, "reference_euler");
  static constexpr std::array<const char*, 3> kTips = {"tips[0]", "tips[1]", "tips[2]"};
  const Eigen::Matrix3d mt = api::tracker_rotation(s.reference_euler).transpose();
  Eigen::Matrix<double, 9, 1> p;
  for (std::size_t f = 0; f < 3; ++f) {
    check_finite(s.tips[f], kTips[f]);
    p.segment<3>(static_cast<Eigen::Index>(3 * f)) = mt * (s.tips[f] - s.reference_position);
  }
  return p;
}

double open_hand_size(const std::vector<api::TrackerSample>& open_hand) {
  if (open_hand.empty())
    throw api::InputError("open_hand", "empty", "calibration needs samples of the open hand");
  double sum = 0;
  for (const auto& s : open_hand) {
    const auto p = fingertip_features(s);
    for (Eigen::Index f = 0; f < 3; ++f) sum += p.segment<3>(3 * f).norm();
  }
  return sum / (3.0 * static_cast<double>(open_hand.size()));
}

namespace {

// The divisor of the features: the hand size, checked, or 1.
double feature_scale(const GraspRecognizerOptions& o, double hand_size_m,
                     const std::string& field) {
  if (!o.normalise_hand_size) return 1.0;
  if (!(hand_size_m > 0) || !std::isfinite(hand_size_m)) {
    throw api::InputError(field, std::to_string(hand_size_m),
                          "the hand size (open_hand_size(), m) must be > 0");
  }
  return hand_size_m;
}

}  // namespace

PostureChanges GraspRecognizer::postures(const std::vector<api::TrackerSample>& samples,
                                         double hand_size_m) const {
  const double scale = feature_scale(options_, hand_size_m, "hand_size_m");
  PostureChanges out;
  int run_symbol = -1;
  int run_length = 0;
  double run_start = 0;
  for (const auto& s : samples) {
    const int sym = clusters_.nearest(fingertip_features(s) / scale);
    if (sym != run_symbol) {
      run_symbol = sym;
      run_length = 0;
      run_start = s.stamp_s;
    }
    ++run_length;
    if (run_length == std::max(options_.min_dwell, 1) &&
        (out.symbols.empty() || out.symbols.back() != sym)) {
      out.symbols.push_back(sym);
      out.stamps.push_back(run_start);
    }
  }
  return out;
}

GraspRecognizer GraspRecognizer::train(const std::vector<GraspExample>& examples,
                                       const GraspRecognizerOptions& options) {
  if (examples.empty()) throw api::InputError("examples", "empty", "training needs demonstrations");
  if (options.min_seq < 1 || options.max_seq < options.min_seq) {
    throw api::InputError("min_seq/max_seq",
                          std::to_string(options.min_seq) + "/" + std::to_string(options.max_seq),
                          "need 1 <= min_seq <= max_seq");
  }
  std::size_t frames = 0;
  for (const auto& e : examples) frames += e.samples.size();
  Eigen::MatrixXd points(9, static_cast<Eigen::Index>(frames));
  Eigen::Index col = 0;
  for (std::size_t i = 0; i < examples.size(); ++i) {
    const double scale = feature_scale(options, examples[i].hand_size_m,
                                       "examples[" + std::to_string(i) + "].hand_size_m");
    for (std::size_t k = 0; k < examples[i].samples.size(); ++k) {
      try {
        points.col(col++) = fingertip_features(examples[i].samples[k]) / scale;
      } catch (const api::InputError& e) {
        throw api::InputError(
            "examples[" + std::to_string(i) + "].samples[" + std::to_string(k) + "]." + e.field(),
            e.value(), "tracker values must be finite");
      }
    }
  }
  GraspRecognizer r(options, KMeans::fit(points, options.clusters, options.seed));

  // One model per grasp label seen in training, trained on its posture sequences.
  std::array<std::vector<std::vector<int>>, api::kHumanGraspCount> per_grasp;
  for (const auto& e : examples) {
    const int label =
        options.model_per_robot_grasp ? static_cast<int>(e.robot) : static_cast<int>(e.human);
    per_grasp[static_cast<std::size_t>(label)].push_back(
        r.postures(e.samples, e.hand_size_m).symbols);
    ++r.label_counts_[static_cast<std::size_t>(e.human)][static_cast<std::size_t>(e.robot)];
  }
  std::mt19937_64 rng(options.seed);
  for (int g = 0; g < api::kHumanGraspCount; ++g) {
    auto& data = per_grasp[static_cast<std::size_t>(g)];
    if (data.empty()) continue;
    Hmm<DiscreteEmission> m{left_right(options.states, 0, 0.6),
                            DiscreteEmission(options.states, options.clusters)};
    m.emission.perturb(rng, 0.2);
    m.emission.set_floor(options.emission_floor);
    (void)baum_welch(m, data, options.training);
    r.models_.push_back(std::move(m));
    r.model_label_.push_back(g);
  }
  return r;
}

std::optional<api::RobotGrasp> GraspRecognizer::robot_for(api::HumanGrasp g) const {
  const auto& counts = label_counts_[static_cast<std::size_t>(g)];
  int best = -1;
  for (int k = 0; k < api::kRobotGraspCount; ++k) {
    if (counts[static_cast<std::size_t>(k)] > 0 &&
        (best < 0 || counts[static_cast<std::size_t>(k)] > counts[static_cast<std::size_t>(best)]))
      best = k;
  }
  if (best < 0) return std::nullopt;
  return static_cast<api::RobotGrasp>(best);
}

std::pair<int, double> GraspRecognizer::best_model(const std::vector<int>& symbols) const {
  int best = -1;
  double best_ll = kLogZero;
  for (std::size_t m = 0; m < models_.size(); ++m) {
    const double ll = log_likelihood(models_[m], symbols);
    if (ll > best_ll) {
      best_ll = ll;
      best = static_cast<int>(m);
    }
  }
  return {best, best_ll};
}

api::Result<GraspResult, std::string> GraspRecognizer::classify(const PostureChanges& p) const {
  using R = api::Result<GraspResult, std::string>;
  if (p.symbols.empty()) return R::fail("no posture changes");
  const auto [m, ll] = best_model(p.symbols);
  if (m < 0)
    return R::fail("no grasp model can produce these " + std::to_string(p.symbols.size()) +
                   " postures");
  const int label = model_label_[static_cast<std::size_t>(m)];
  const int length = static_cast<int>(p.symbols.size());
  if (options_.model_per_robot_grasp) {
    return R::ok({std::nullopt, static_cast<api::RobotGrasp>(label), ll, length, p.stamps.front()});
  }
  const auto h = static_cast<api::HumanGrasp>(label);
  return R::ok({h, *robot_for(h), ll, length, p.stamps.front()});
}

api::Result<GraspResult, std::string> GraspRecognizer::segment_and_classify(
    const std::vector<api::TrackerSample>& history, double hand_size_m) const {
  using R = api::Result<GraspResult, std::string>;
  const PostureChanges all = postures(history, hand_size_m);
  const int available = static_cast<int>(all.symbols.size());
  if (available < options_.min_seq) {
    return R::fail("only " + std::to_string(available) + " posture changes; a grasp needs " +
                   std::to_string(options_.min_seq));
  }
  // Eq. 5 in log space: log a_i = max_j log P(window_i | j) - (maxSeqL - i) log L.
  const double log_l = std::log(static_cast<double>(options_.clusters));
  int best_len = -1;
  double best_score = kLogZero;
  for (int i = options_.min_seq; i <= std::min(options_.max_seq, available); ++i) {
    const std::vector<int> window(all.symbols.end() - i, all.symbols.end());
    const double ll = best_model(window).second;
    if (ll == kLogZero) continue;
    const double score = ll - (options_.max_seq - i) * log_l;
    if (score > best_score) {
      best_score = score;
      best_len = i;
    }
  }
  if (best_len < 0) return R::fail("no grasp model fits the last posture changes");
  PostureChanges window;
  window.symbols.assign(all.symbols.end() - best_len, all.symbols.end());
  window.stamps.assign(all.stamps.end() - best_len, all.stamps.end());
  return classify(window);  // eq. 6
}

namespace {

using nlohmann::json;

// A model's grasp label as its name in the file, and back.
std::string label_name(int label, bool per_robot) {
  return std::string(per_robot ? api::to_string(static_cast<api::RobotGrasp>(label))
                               : api::to_string(static_cast<api::HumanGrasp>(label)));
}

// Member `key` of the object `j` at `where`, of the type `ok` checks.
const json& need(const json& j, const std::string& where, const char* key,
                 bool (json::*ok)() const noexcept, const char* expected) {
  const std::string field = where + "." + key;
  if (!j.is_object() || !j.contains(key))
    throw ModelFormatError(field, "missing", std::string("required: ") + expected);
  const json& v = j.at(key);
  if (!(v.*ok)())
    throw ModelFormatError(field, v.dump().substr(0, 40), std::string("expected ") + expected);
  return v;
}

int need_int(const json& j, const std::string& where, const char* key, int lo, int hi) {
  const json& v = need(j, where, key, &json::is_number_integer, "an integer");
  const auto x = v.get<long long>();
  if (x < lo || x > hi) {
    throw ModelFormatError(
        where + "." + key, v.dump(),
        "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return static_cast<int>(x);
}

}  // namespace

void GraspRecognizer::save(const std::filesystem::path& path, const std::string& trained_on) const {
  const auto& o = options_;
  json counts = json::object();
  for (int h = 0; h < api::kHumanGraspCount; ++h) {
    json row = json::object();
    for (int r = 0; r < api::kRobotGraspCount; ++r) {
      const int n = label_counts_[static_cast<std::size_t>(h)][static_cast<std::size_t>(r)];
      if (n > 0) row[label_name(r, true)] = n;
    }
    if (!row.empty()) counts[label_name(h, false)] = row;
  }
  json centres = json::array();
  for (Eigen::Index k = 0; k < clusters_.centres().cols(); ++k) {
    const Eigen::VectorXd c = clusters_.centres().col(k);
    centres.push_back(std::vector<double>(c.data(), c.data() + c.size()));
  }
  const json grasp = {{"version", kGraspFormatVersion},
                      {"options",
                       {{"clusters", o.clusters},
                        {"states", o.states},
                        {"min_seq", o.min_seq},
                        {"max_seq", o.max_seq},
                        {"seed", o.seed},
                        {"emission_floor", o.emission_floor},
                        {"min_dwell", o.min_dwell},
                        {"model_per_robot_grasp", o.model_per_robot_grasp},
                        {"normalise_hand_size", o.normalise_hand_size}}},
                      {"centres", centres},
                      {"label_counts", counts},
                      {"trained_on", trained_on}};
  std::vector<NamedHmm<DiscreteEmission>> named;
  for (std::size_t m = 0; m < models_.size(); ++m) {
    named.push_back({label_name(model_label_[m], o.model_per_robot_grasp), models_[m]});
  }
  save_models(path, named, json{{"grasp", grasp}});
}

GraspRecognizer GraspRecognizer::load(const std::filesystem::path& path) {
  try {
    json extra;
    auto models = load_discrete_models(path, &extra);
    const json& g = need(extra, "file", "grasp", &json::is_object,
                         "an object (a grasp model file, pbd-eval grasps --save-model)");
    const int version = need_int(g, "grasp", "version", 0, 1 << 30);
    if (version != kGraspFormatVersion) {
      throw ModelFormatError("grasp.version", std::to_string(version),
                             "this build reads version " + std::to_string(kGraspFormatVersion));
    }
    const json& jo = need(g, "grasp", "options", &json::is_object, "an object");
    GraspRecognizerOptions o;
    o.clusters = need_int(jo, "grasp.options", "clusters", 1, 100000);
    o.states = need_int(jo, "grasp.options", "states", 1, 1000);
    o.min_seq = need_int(jo, "grasp.options", "min_seq", 1, 100000);
    o.max_seq = need_int(jo, "grasp.options", "max_seq", o.min_seq, 100000);
    o.seed = need(jo, "grasp.options", "seed", &json::is_number_unsigned, "an unsigned integer")
                 .get<std::uint64_t>();
    o.emission_floor =
        need(jo, "grasp.options", "emission_floor", &json::is_number, "a number").get<double>();
    o.min_dwell = need_int(jo, "grasp.options", "min_dwell", 1, 1000);
    o.model_per_robot_grasp =
        need(jo, "grasp.options", "model_per_robot_grasp", &json::is_boolean, "true or false")
            .get<bool>();
    o.normalise_hand_size =
        need(jo, "grasp.options", "normalise_hand_size", &json::is_boolean, "true or false")
            .get<bool>();

    const json& jc = need(g, "grasp", "centres", &json::is_array, "an array of clusters");
    if (static_cast<int>(jc.size()) != o.clusters) {
      throw ModelFormatError("grasp.centres", std::to_string(jc.size()) + " rows",
                             "expected grasp.options.clusters = " + std::to_string(o.clusters));
    }
    Eigen::MatrixXd centres(9, o.clusters);
    for (std::size_t k = 0; k < jc.size(); ++k) {
      const std::string field = "grasp.centres[" + std::to_string(k) + "]";
      if (!jc[k].is_array() || jc[k].size() != 9) {
        throw ModelFormatError(field, jc[k].dump().substr(0, 40),
                               "expected 9 numbers (3 fingertips, xyz)");
      }
      for (std::size_t d = 0; d < 9; ++d) {
        if (!jc[k][d].is_number() || !std::isfinite(jc[k][d].get<double>())) {
          throw ModelFormatError(field + "[" + std::to_string(d) + "]", jc[k][d].dump(),
                                 "expected a finite number");
        }
        centres(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(k)) =
            jc[k][d].get<double>();
      }
    }
    GraspRecognizer r(o, KMeans(centres));

    const json& jl = need(g, "grasp", "label_counts", &json::is_object, "an object");
    for (const auto& [human, row] : jl.items()) {
      const std::string field = "grasp.label_counts." + human;
      const auto h = api::human_grasp_from_string(human);
      if (!h) throw ModelFormatError(field, human, "not a human grasp name");
      if (!row.is_object())
        throw ModelFormatError(field, row.dump().substr(0, 40), "expected an object");
      for (const auto& [robot, n] : row.items()) {
        const auto rg = api::robot_grasp_from_string(robot);
        if (!rg)
          throw ModelFormatError(field + "." + robot, robot,
                                 "not a robot grasp name (wrap, precision, sphere)");
        if (!n.is_number_unsigned())
          throw ModelFormatError(field + "." + robot, n.dump(), "expected a count");
        r.label_counts_[static_cast<std::size_t>(*h)][static_cast<std::size_t>(*rg)] = n.get<int>();
      }
    }
    if (models.empty())
      throw ModelFormatError("models", "[]", "a grasp recogniser needs at least one model");
    std::set<int> seen;
    for (std::size_t m = 0; m < models.size(); ++m) {
      const std::string field = "models[" + std::to_string(m) + "]";
      const auto& name = models[m].name;
      std::optional<int> label;
      if (o.model_per_robot_grasp) {
        if (const auto rg = api::robot_grasp_from_string(name)) label = static_cast<int>(*rg);
      } else if (const auto h = api::human_grasp_from_string(name)) {
        label = static_cast<int>(*h);
        if (!r.robot_for(*h))
          throw ModelFormatError(field + ".name", name,
                                 "no grasp.label_counts for this human grasp");
      }
      if (!label) {
        throw ModelFormatError(field + ".name", name,
                               o.model_per_robot_grasp ? "expected a robot grasp name"
                                                       : "expected a human grasp name");
      }
      if (!seen.insert(*label).second)
        throw ModelFormatError(field + ".name", name, "two models of one grasp");
      const auto& e = models[m].model.emission;
      if (e.states() != o.states || e.symbols() != o.clusters) {
        throw ModelFormatError(field + ".emission.prob",
                               std::to_string(e.states()) + "x" + std::to_string(e.symbols()),
                               "expected grasp.options states x clusters = " +
                                   std::to_string(o.states) + "x" + std::to_string(o.clusters));
      }
      r.models_.push_back(std::move(models[m].model));
      r.model_label_.push_back(*label);
    }
    return r;
  } catch (const ModelFormatError& e) {
    // The message names the file; field() stays the member's name.
    const std::string prefix = e.field() + " = '" + e.value() + "': ";
    const std::string what = e.what();
    const std::string reason = what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what;
    throw ModelFormatError(e.field(), e.value(),
                           reason + " (grasp model file " + path.string() + ")");
  }
}

}  // namespace pbd::learning
