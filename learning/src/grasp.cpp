#include "pbd/learning/grasp.hpp"

#include <cmath>
#include <random>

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
  if (open_hand.empty()) throw api::InputError("open_hand", "empty", "calibration needs samples of the open hand");
  double sum = 0;
  for (const auto& s : open_hand) {
    const auto p = fingertip_features(s);
    for (Eigen::Index f = 0; f < 3; ++f) sum += p.segment<3>(3 * f).norm();
  }
  return sum / (3.0 * static_cast<double>(open_hand.size()));
}

namespace {

// The divisor of the features: the hand size, checked, or 1.
double feature_scale(const GraspRecognizerOptions& o, double hand_size_m, const std::string& field) {
  if (!o.normalise_hand_size) return 1.0;
  if (!(hand_size_m > 0) || !std::isfinite(hand_size_m)) {
    throw api::InputError(field, std::to_string(hand_size_m), "the hand size (open_hand_size(), m) must be > 0");
  }
  return hand_size_m;
}

}  // namespace

PostureChanges GraspRecognizer::postures(const std::vector<api::TrackerSample>& samples, double hand_size_m) const {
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
    if (run_length == std::max(options_.min_dwell, 1) && (out.symbols.empty() || out.symbols.back() != sym)) {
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
    throw api::InputError("min_seq/max_seq", std::to_string(options.min_seq) + "/" + std::to_string(options.max_seq),
                          "need 1 <= min_seq <= max_seq");
  }
  std::size_t frames = 0;
  for (const auto& e : examples) frames += e.samples.size();
  Eigen::MatrixXd points(9, static_cast<Eigen::Index>(frames));
  Eigen::Index col = 0;
  for (std::size_t i = 0; i < examples.size(); ++i) {
    const double scale = feature_scale(options, examples[i].hand_size_m, "examples[" + std::to_string(i) + "].hand_size_m");
    for (std::size_t k = 0; k < examples[i].samples.size(); ++k) {
      try {
        points.col(col++) = fingertip_features(examples[i].samples[k]) / scale;
      } catch (const api::InputError& e) {
        throw api::InputError("examples[" + std::to_string(i) + "].samples[" + std::to_string(k) + "]." + e.field(),
                              e.value(), "tracker values must be finite");
      }
    }
  }
  GraspRecognizer r(options, KMeans::fit(points, options.clusters, options.seed));

  // One model per grasp label seen in training, trained on its posture sequences.
  std::array<std::vector<std::vector<int>>, api::kHumanGraspCount> per_grasp;
  for (const auto& e : examples) {
    const int label = options.model_per_robot_grasp ? static_cast<int>(e.robot) : static_cast<int>(e.human);
    per_grasp[static_cast<std::size_t>(label)].push_back(r.postures(e.samples, e.hand_size_m).symbols);
    ++r.label_counts_[static_cast<std::size_t>(e.human)][static_cast<std::size_t>(e.robot)];
  }
  std::mt19937_64 rng(options.seed);
  for (int g = 0; g < api::kHumanGraspCount; ++g) {
    auto& data = per_grasp[static_cast<std::size_t>(g)];
    if (data.empty()) continue;
    Hmm<DiscreteEmission> m{left_right(options.states, 0, 0.6), DiscreteEmission(options.states, options.clusters)};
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
    if (counts[static_cast<std::size_t>(k)] > 0 && (best < 0 || counts[static_cast<std::size_t>(k)] > counts[static_cast<std::size_t>(best)])) best = k;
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
  if (m < 0) return R::fail("no grasp model can produce these " + std::to_string(p.symbols.size()) + " postures");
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

}  // namespace pbd::learning
