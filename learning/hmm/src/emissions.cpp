#include "pbd/learning/hmm/emissions.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "pbd/api/error.hpp"
#include "pbd/learning/hmm/hmm.hpp"
#include "pbd/learning/hmm/kmeans.hpp"

namespace pbd::learning {

namespace {

void check_sequence_not_empty(std::size_t n) {
  if (n == 0) throw api::InputError("observations", "empty", "a sequence needs at least one frame");
}

void check_state(int state, int n) {
  if (state < 0 || state >= n) {
    throw api::InputError("state", std::to_string(state),
                          "must be in [0, " + std::to_string(n) + ")");
  }
}

}  // namespace

// ---------------------------------------------------------------- discrete

DiscreteEmission::DiscreteEmission(int n_states, int n_symbols)
    : DiscreteEmission(Eigen::MatrixXd::Constant(std::max(n_states, 0), std::max(n_symbols, 0),
                                                 n_symbols > 0 ? 1.0 / n_symbols : 0.0)) {}

DiscreteEmission::DiscreteEmission(Eigen::MatrixXd prob) : prob_(std::move(prob)) {
  if (prob_.rows() < 1 || prob_.cols() < 1) {
    throw api::InputError("emission.prob",
                          std::to_string(prob_.rows()) + "x" + std::to_string(prob_.cols()),
                          "needs at least one state and one symbol");
  }
  for (Eigen::Index j = 0; j < prob_.rows(); ++j) {
    for (Eigen::Index k = 0; k < prob_.cols(); ++k) {
      if (!std::isfinite(prob_(j, k)) || prob_(j, k) < 0) {
        throw api::InputError("emission.prob[" + std::to_string(j) + "][" + std::to_string(k) + "]",
                              std::to_string(prob_(j, k)), "a probability >= 0");
      }
    }
    const double s = prob_.row(j).sum();
    if (std::abs(s - 1) > 1e-6) {
      throw api::InputError("emission.prob[" + std::to_string(j) + "]", std::to_string(s),
                            "must sum to 1");
    }
  }
  log_prob_ = prob_.array().log().matrix();
}

void DiscreteEmission::perturb(std::mt19937_64& rng, double amount) {
  std::uniform_real_distribution<double> u(1 - amount, 1 + amount);
  for (Eigen::Index j = 0; j < prob_.rows(); ++j) {
    for (Eigen::Index k = 0; k < prob_.cols(); ++k) prob_(j, k) *= u(rng);
    prob_.row(j) /= prob_.row(j).sum();
  }
  log_prob_ = prob_.array().log().matrix();
}

void DiscreteEmission::log_likelihoods(const Sequence& s, Eigen::MatrixXd& out) const {
  check_sequence_not_empty(s.size());
  out.resize(static_cast<Eigen::Index>(s.size()), prob_.rows());
  for (std::size_t t = 0; t < s.size(); ++t) {
    const int k = s[t];
    if (k < 0 || k >= symbols()) {
      throw api::InputError("observations[" + std::to_string(t) + "]", std::to_string(k),
                            "a symbol in [0, " + std::to_string(symbols()) + ")");
    }
    out.row(static_cast<Eigen::Index>(t)) = log_prob_.col(k).transpose();
  }
}

DiscreteEmission::Accumulator DiscreteEmission::make_accumulator() const {
  return {Eigen::MatrixXd::Zero(prob_.rows(), prob_.cols())};
}

void DiscreteEmission::accumulate(Accumulator& acc, int state, const Sequence& s,
                                  const Eigen::Ref<const Eigen::VectorXd>& gamma) const {
  check_state(state, states());
  for (std::size_t t = 0; t < s.size(); ++t)
    acc.counts(state, s[t]) += gamma(static_cast<Eigen::Index>(t));
}

void DiscreteEmission::update(const Accumulator& acc) {
  for (Eigen::Index j = 0; j < prob_.rows(); ++j) {
    const double total = acc.counts.row(j).sum();
    if (!(total > 0)) continue;
    Eigen::RowVectorXd row = acc.counts.row(j) / total;
    row = row.cwiseMax(floor_);
    prob_.row(j) = row / row.sum();
  }
  log_prob_ = prob_.array().log().matrix();
}

void DiscreteEmission::set_floor(double floor) {
  if (!(floor > 0 && floor <= 1.0 / symbols())) {
    throw api::InputError("floor", std::to_string(floor), "must be in (0, 1/symbols]");
  }
  floor_ = floor;
}

// ---------------------------------------------------------------- diagonal GMM

DiagGmmEmission::DiagGmmEmission(int n_states, int n_components, int dims)
    : n_states_(n_states), n_components_(n_components), dims_(dims) {
  if (n_states < 1) throw api::InputError("n_states", std::to_string(n_states), "at least 1");
  if (n_components < 1)
    throw api::InputError("n_components", std::to_string(n_components), "at least 1");
  if (dims < 1) throw api::InputError("dims", std::to_string(dims), "at least 1");
  const int c = n_states * n_components;
  weights_ = Eigen::MatrixXd::Constant(n_components, n_states, 1.0 / n_components);
  means_ = Eigen::MatrixXd::Zero(dims, c);
  vars_ = Eigen::MatrixXd::Ones(dims, c);
  var_floor_ = Eigen::VectorXd::Constant(dims, 1e-6);
  refresh_constants();
}

void DiagGmmEmission::refresh_constants() {
  const int c = n_states_ * n_components_;
  inv_vars_ = vars_.cwiseInverse();
  log_const_.resize(c);
  const double log_2pi = std::log(2 * std::numbers::pi);
  for (int j = 0; j < n_states_; ++j) {
    for (int m = 0; m < n_components_; ++m) {
      const int i = index(j, m);
      const double w = weights_(m, j);
      log_const_(i) = (w > 0 ? std::log(w) : kLogZero) -
                      0.5 * (dims_ * log_2pi + vars_.col(i).array().log().sum());
    }
  }
}

void DiagGmmEmission::set_component(int j, int m, double weight, const Eigen::VectorXd& mean,
                                    const Eigen::VectorXd& variance) {
  check_state(j, n_states_);
  if (m < 0 || m >= n_components_)
    throw api::InputError("component", std::to_string(m), "out of range");
  if (!(weight >= 0 && weight <= 1))
    throw api::InputError("weight", std::to_string(weight), "in [0, 1]");
  if (mean.size() != dims_ || variance.size() != dims_) {
    throw api::InputError("mean/variance",
                          std::to_string(mean.size()) + "/" + std::to_string(variance.size()),
                          "must have " + std::to_string(dims_) + " entries");
  }
  if (!mean.allFinite()) throw api::InputError("mean", "non-finite", "all entries finite");
  if (!variance.allFinite() || (variance.array() <= 0).any()) {
    throw api::InputError("variance", "<= 0 or non-finite", "all entries finite and > 0");
  }
  weights_(m, j) = weight;
  means_.col(index(j, m)) = mean;
  vars_.col(index(j, m)) = variance;
  refresh_constants();
}

void DiagGmmEmission::set_variance_floor(const Eigen::VectorXd& floor) {
  if (floor.size() != dims_ || !floor.allFinite() || (floor.array() <= 0).any()) {
    throw api::InputError("variance_floor", std::to_string(floor.size()) + " entries",
                          std::to_string(dims_) + " finite entries > 0");
  }
  var_floor_ = floor;
}

double DiagGmmEmission::component_log_density(int c,
                                              const Eigen::Ref<const Eigen::VectorXd>& x) const {
  return log_const_(c) -
         0.5 * ((x - means_.col(c)).array().square() * inv_vars_.col(c).array()).sum();
}

namespace {
void check_frames(const Eigen::MatrixXd& s, int dims) {
  if (s.cols() == 0)
    throw api::InputError("observations", "empty", "a sequence needs at least one frame");
  if (s.rows() != dims) {
    throw api::InputError("observations", std::to_string(s.rows()) + " dimensions",
                          "frames must have " + std::to_string(dims) + " dimensions");
  }
  for (Eigen::Index t = 0; t < s.cols(); ++t) {
    for (Eigen::Index d = 0; d < s.rows(); ++d) {
      if (!std::isfinite(s(d, t))) {
        throw api::InputError("observations[" + std::to_string(t) + "][" + std::to_string(d) + "]",
                              std::to_string(s(d, t)), "must be finite");
      }
    }
  }
}
}  // namespace

void DiagGmmEmission::init_uniform_segmentation(const std::vector<Sequence>& data) {
  // Frames of each state under a uniform cut of every sequence.
  std::vector<std::vector<int>> states(data.size());
  for (std::size_t q = 0; q < data.size(); ++q) {
    const Eigen::Index T = data[q].cols();
    states[q].resize(static_cast<std::size_t>(T));
    for (Eigen::Index t = 0; t < T; ++t) {
      states[q][static_cast<std::size_t>(t)] =
          static_cast<int>(std::min<Eigen::Index>(t * n_states_ / T, n_states_ - 1));
    }
  }
  init_segmentation(data, states);
}

void DiagGmmEmission::init_segmentation(const std::vector<Sequence>& data,
                                        const std::vector<std::vector<int>>& states) {
  if (data.empty()) throw api::InputError("data", "empty", "needs at least one sequence");
  if (states.size() != data.size()) {
    throw api::InputError("states", std::to_string(states.size()) + " sequences",
                          "must match data's " + std::to_string(data.size()));
  }
  std::vector<std::vector<Eigen::Index>> owner_seq(static_cast<std::size_t>(n_states_));
  std::vector<std::vector<Eigen::Index>> owner_col(static_cast<std::size_t>(n_states_));
  Eigen::VectorXd g_sum = Eigen::VectorXd::Zero(dims_), g_sum2 = Eigen::VectorXd::Zero(dims_);
  double g_n = 0;
  for (std::size_t q = 0; q < data.size(); ++q) {
    const auto& seq = data[q];
    check_frames(seq, dims_);
    const Eigen::Index T = seq.cols();
    if (static_cast<Eigen::Index>(states[q].size()) != T) {
      throw api::InputError("states[" + std::to_string(q) + "]",
                            std::to_string(states[q].size()) + " entries",
                            "must have one per frame (" + std::to_string(T) + ")");
    }
    for (Eigen::Index t = 0; t < T; ++t) {
      const int state = states[q][static_cast<std::size_t>(t)];
      if (state < 0 || state >= n_states_) {
        throw api::InputError("states[" + std::to_string(q) + "][" + std::to_string(t) + "]",
                              std::to_string(state),
                              "must be in [0, " + std::to_string(n_states_) + ")");
      }
      const auto j = static_cast<std::size_t>(state);
      owner_seq[j].push_back(static_cast<Eigen::Index>(q));
      owner_col[j].push_back(t);
      g_sum += seq.col(t);
      g_sum2 += seq.col(t).cwiseAbs2();
      g_n += 1;
    }
  }
  const Eigen::VectorXd g_mean = g_sum / g_n;
  const Eigen::VectorXd g_var = (g_sum2 / g_n - g_mean.cwiseAbs2()).cwiseMax(1e-8);
  var_floor_ = (0.01 * g_var).cwiseMax(1e-8);
  for (int j = 0; j < n_states_; ++j) {
    const auto& qs = owner_seq[static_cast<std::size_t>(j)];
    const auto& cs = owner_col[static_cast<std::size_t>(j)];
    Eigen::MatrixXd pts(dims_, static_cast<Eigen::Index>(qs.size()));
    for (std::size_t i = 0; i < qs.size(); ++i)
      pts.col(static_cast<Eigen::Index>(i)) = data[static_cast<std::size_t>(qs[i])].col(cs[i]);
    // Components from K-means on the state's frames (seeded by the state),
    // each with the mean and variance of its cluster; with too few frames,
    // every component starts from the global statistics.
    std::vector<int> assign(static_cast<std::size_t>(pts.cols()), 0);
    Eigen::MatrixXd centres = g_mean.replicate(1, n_components_);
    if (pts.cols() >= n_components_) {
      const KMeans km = KMeans::fit(pts, n_components_, static_cast<std::uint64_t>(j) + 1);
      centres = km.centres();
      for (Eigen::Index p = 0; p < pts.cols(); ++p)
        assign[static_cast<std::size_t>(p)] = km.nearest(pts.col(p));
    }
    for (int m = 0; m < n_components_; ++m) {
      Eigen::VectorXd sum = Eigen::VectorXd::Zero(dims_), sum2 = Eigen::VectorXd::Zero(dims_);
      double n = 0;
      for (Eigen::Index p = 0; p < pts.cols(); ++p) {
        if (assign[static_cast<std::size_t>(p)] != m) continue;
        sum += pts.col(p);
        sum2 += pts.col(p).cwiseAbs2();
        n += 1;
      }
      const int c = index(j, m);
      if (n >= 2) {
        means_.col(c) = sum / n;
        vars_.col(c) = (sum2 / n - means_.col(c).cwiseAbs2()).cwiseMax(var_floor_);
      } else {
        means_.col(c) = centres.col(m);
        vars_.col(c) = g_var;
      }
      weights_(m, j) = std::max(n, 1.0);
    }
    weights_.col(j) /= weights_.col(j).sum();
  }
  refresh_constants();
}

void DiagGmmEmission::log_likelihoods(const Sequence& s, Eigen::MatrixXd& out) const {
  check_frames(s, dims_);
  const Eigen::Index T = s.cols();
  out.resize(T, n_states_);
  Eigen::VectorXd comp(n_components_);
  for (Eigen::Index t = 0; t < T; ++t) {
    for (int j = 0; j < n_states_; ++j) {
      for (int m = 0; m < n_components_; ++m)
        comp(m) = component_log_density(index(j, m), s.col(t));
      out(t, j) = n_components_ == 1 ? comp(0) : log_sum_exp(comp);
    }
  }
}

DiagGmmEmission::Accumulator DiagGmmEmission::make_accumulator() const {
  const int c = n_states_ * n_components_;
  return {Eigen::VectorXd::Zero(c), Eigen::MatrixXd::Zero(dims_, c),
          Eigen::MatrixXd::Zero(dims_, c)};
}

void DiagGmmEmission::accumulate(Accumulator& acc, int state, const Sequence& s,
                                 const Eigen::Ref<const Eigen::VectorXd>& gamma) const {
  check_state(state, n_states_);
  Eigen::VectorXd comp(n_components_);
  for (Eigen::Index t = 0; t < s.cols(); ++t) {
    const double g = gamma(t);
    if (g <= 0) continue;
    for (int m = 0; m < n_components_; ++m)
      comp(m) = component_log_density(index(state, m), s.col(t));
    const double total = log_sum_exp(comp);
    if (total == kLogZero) continue;
    for (int m = 0; m < n_components_; ++m) {
      const double r = g * std::exp(comp(m) - total);
      const int c = index(state, m);
      acc.occ(c) += r;
      acc.sum.col(c) += r * s.col(t);
      acc.sum2.col(c) += r * s.col(t).cwiseAbs2();
    }
  }
}

void DiagGmmEmission::update(const Accumulator& acc) {
  for (int j = 0; j < n_states_; ++j) {
    double state_occ = 0;
    for (int m = 0; m < n_components_; ++m) state_occ += acc.occ(index(j, m));
    if (!(state_occ > kMinOccupancy)) continue;
    for (int m = 0; m < n_components_; ++m) {
      const int c = index(j, m);
      const double n = acc.occ(c);
      weights_(m, j) = std::max(n / state_occ, 1e-8);
      if (n < kMinOccupancy) continue;
      means_.col(c) = acc.sum.col(c) / n;
      vars_.col(c) = (acc.sum2.col(c) / n - means_.col(c).cwiseAbs2()).cwiseMax(var_floor_);
    }
    weights_.col(j) /= weights_.col(j).sum();
  }
  refresh_constants();
}

}  // namespace pbd::learning
