#include "pbd/learning/grasps/grasp.hpp"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <set>

#include "pbd/api/error.hpp"
#include "pbd/api/json_reader.hpp"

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

using LabelCounts = std::array<std::array<int, api::kRobotGraspCount>, api::kHumanGraspCount>;

GraspRecognizerOptions read_options(const api::JsonReader& in) {
  in.object();
  GraspRecognizerOptions o;
  o.clusters = in.at("clusters").integer(1, 100000);
  o.states = in.at("states").integer(1, 1000);
  o.min_seq = in.at("min_seq").integer(1, 100000);
  o.max_seq = in.at("max_seq").integer(o.min_seq, 100000);
  o.seed = in.at("seed").unsigned_integer();
  o.emission_floor = in.at("emission_floor").number();
  o.min_dwell = in.at("min_dwell").integer(1, 1000);
  o.model_per_robot_grasp = in.at("model_per_robot_grasp").boolean();
  o.normalise_hand_size = in.at("normalise_hand_size").boolean();
  return o;
}

// One column of 9 numbers (3 fingertips, xyz) per cluster.
Eigen::MatrixXd read_centres(const api::JsonReader& in, int clusters) {
  const auto rows = in.array();
  if (static_cast<int>(rows.size()) != clusters) {
    throw api::InputError(in.field(), std::to_string(rows.size()) + " rows",
                          "expected grasp.options.clusters = " + std::to_string(clusters));
  }
  Eigen::MatrixXd centres(9, clusters);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const auto c = rows[k].numbers(9);
    for (std::size_t d = 0; d < 9; ++d)
      centres(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(k)) = c[d];
  }
  return centres;
}

// {human grasp: {robot grasp: count}}, the pairs left out counting 0.
LabelCounts read_label_counts(const api::JsonReader& in) {
  LabelCounts counts{};
  for (const auto& [human, row] : in.members()) {
    const auto h = api::human_grasp_from_string(human);
    if (!h) throw api::InputError(row.field(), human, "not a human grasp name");
    for (const auto& [robot, n] : row.members()) {
      const auto rg = api::robot_grasp_from_string(robot);
      if (!rg)
        throw api::InputError(n.field(), robot, "not a robot grasp name (wrap, precision, sphere)");
      counts[static_cast<std::size_t>(*h)][static_cast<std::size_t>(*rg)] =
          n.integer(0, std::numeric_limits<int>::max());
    }
  }
  return counts;
}

// The "grasp" member of a model file. Its fields are named from the file's
// top level ("grasp.version"), as the models' are ("models[0].name").
api::JsonReader grasp_member(const api::JsonReader& file) {
  const auto g = file.find("grasp");
  if (!g) {
    throw api::InputError("file.grasp", "",
                          "required: an object (a grasp model file, pbd-eval grasps --save-model)");
  }
  return api::JsonReader(g->object().raw(), "grasp");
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
    const api::JsonReader g = grasp_member(api::JsonReader(extra, "file"));
    const api::JsonReader version = g.at("version");
    if (version.integer() != kGraspFormatVersion)
      version.fail("this build reads version " + std::to_string(kGraspFormatVersion));
    const GraspRecognizerOptions o = read_options(g.at("options"));
    GraspRecognizer r(o, KMeans(read_centres(g.at("centres"), o.clusters)));
    r.label_counts_ = read_label_counts(g.at("label_counts"));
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
  } catch (const api::InputError& e) {
    // The message names the file; field() stays the member's name.
    throw ModelFormatError(e.field(), e.value(),
                           e.reason() + " (grasp model file " + path.string() + ")");
  }
}

}  // namespace pbd::learning
