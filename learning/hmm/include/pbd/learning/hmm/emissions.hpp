#pragma once

// Emission models for pbd::learning HMMs. Each turns an observation
// sequence into the T x N matrix of log-likelihoods the algorithms of
// hmm.hpp take, and re-estimates itself from state posteriors (the M-step of
// Baum-Welch). Both have the same shape so that training code is shared:
//   using Sequence = ...;                       one observation sequence
//   int states() const;
//   void log_likelihoods(const Sequence&, Eigen::MatrixXd& out) const;  // T x N
//   Accumulator make_accumulator() const;
//   void accumulate(Accumulator&, int state, const Sequence&, gamma) const;
//   void update(const Accumulator&);
//   static size_t length(const Sequence&);

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

namespace pbd::learning {

/// Discrete emissions: state j emits symbol k in [0, K) with prob(j, k).
class DiscreteEmission {
 public:
  /// A sequence of symbols in [0, symbols()).
  using Sequence = std::vector<int>;

  /// Uniform emissions for `n_states` states over `n_symbols` symbols.
  DiscreteEmission(int n_states, int n_symbols);
  /// Emissions from an N x K row-stochastic matrix; throws api::InputError
  /// naming a bad entry.
  explicit DiscreteEmission(Eigen::MatrixXd prob);

  [[nodiscard]] int states() const noexcept { return static_cast<int>(prob_.rows()); }
  [[nodiscard]] int symbols() const noexcept { return static_cast<int>(prob_.cols()); }
  /// N x K emission probabilities.
  [[nodiscard]] const Eigen::MatrixXd& prob() const noexcept { return prob_; }
  /// Frames in `s`.
  static std::size_t length(const Sequence& s) noexcept { return s.size(); }

  /// Adds small seeded noise to every row (then renormalises), to break the
  /// symmetry of a uniform start before Baum-Welch.
  void perturb(std::mt19937_64& rng, double amount = 0.1);

  /// out(t, j) = log prob(j, s[t]). Throws api::InputError for an empty
  /// sequence or a symbol out of range, naming its index.
  void log_likelihoods(const Sequence& s, Eigen::MatrixXd& out) const;

  /// Expected symbol counts per state.
  struct Accumulator {
    Eigen::MatrixXd counts;  ///< N x K
  };
  [[nodiscard]] Accumulator make_accumulator() const;
  /// Adds gamma(t) to counts(state, s[t]) for every frame t.
  void accumulate(Accumulator& acc, int state, const Sequence& s,
                  const Eigen::Ref<const Eigen::VectorXd>& gamma) const;
  /// Re-estimates: prob(j, k) = counts(j, k) / sum_k counts(j, k), floored at
  /// floor() so that an unseen symbol does not make a sequence impossible.
  /// A state that got no occupancy keeps its old row.
  void update(const Accumulator& acc);

  /// Smallest emission probability after re-estimation (default 1e-5). A
  /// larger floor smooths models trained on few sequences. Throws
  /// api::InputError outside (0, 1/K].
  void set_floor(double floor);
  [[nodiscard]] double floor() const noexcept { return floor_; }

 private:
  double floor_ = 1e-5;
  Eigen::MatrixXd prob_;
  Eigen::MatrixXd log_prob_;
};

/// Continuous emissions: per state a mixture of M Gaussians with diagonal
/// covariance in D dimensions.
class DiagGmmEmission {
 public:
  /// A sequence of D-dimensional frames, one column per frame (D x T).
  using Sequence = Eigen::MatrixXd;

  /// N states of M components each, in D dimensions: unit weights split
  /// equally, zero means, unit variances.
  DiagGmmEmission(int n_states, int n_components, int dims);

  [[nodiscard]] int states() const noexcept { return n_states_; }
  [[nodiscard]] int components() const noexcept { return n_components_; }
  [[nodiscard]] int dims() const noexcept { return dims_; }
  static std::size_t length(const Sequence& s) noexcept {
    return static_cast<std::size_t>(s.cols());
  }

  /// Weights of state j's components (M-vector, sums to 1).
  [[nodiscard]] Eigen::VectorXd weights(int j) const { return weights_.col(j); }
  /// Mean of component m of state j (D-vector).
  [[nodiscard]] Eigen::VectorXd mean(int j, int m) const { return means_.col(index(j, m)); }
  /// Variances of component m of state j (D-vector).
  [[nodiscard]] Eigen::VectorXd variance(int j, int m) const { return vars_.col(index(j, m)); }
  /// Sets component m of state j. Throws api::InputError for a wrong size, a
  /// non-finite value or a variance <= 0.
  void set_component(int j, int m, double weight, const Eigen::VectorXd& mean,
                     const Eigen::VectorXd& variance);
  /// Variance floor applied by update(), per dimension (D-vector, > 0).
  void set_variance_floor(const Eigen::VectorXd& floor);
  [[nodiscard]] const Eigen::VectorXd& variance_floor() const noexcept { return var_floor_; }

  /// Initialises every state from `data` cut into N equal parts per
  /// sequence (HTK's uniform segmentation): its M components from K-means on
  /// the state's frames (weights, means and variances of the clusters), and
  /// the variance floor at 1% of the global variance. Throws for empty data
  /// or a wrong dimension.
  void init_uniform_segmentation(const std::vector<Sequence>& data);

  /// As init_uniform_segmentation(), but frame t of data[q] belongs to state
  /// states[q][t] (one entry per frame, each in [0, N)): for topologies
  /// where a cut in time is not the right start, such as parallel chains.
  /// A state given no frames starts from the global statistics. Throws
  /// api::InputError for a size mismatch or a state out of range.
  void init_segmentation(const std::vector<Sequence>& data,
                         const std::vector<std::vector<int>>& states);

  /// out(t, j) = log sum_m w_jm N(x_t; mu_jm, diag var_jm). Throws
  /// api::InputError for a wrong dimension, an empty sequence, or a NaN or
  /// infinite value, naming frame and dimension.
  void log_likelihoods(const Sequence& s, Eigen::MatrixXd& out) const;

  /// Occupancy, first and second moments per state component.
  struct Accumulator {
    Eigen::VectorXd occ;   ///< N*M
    Eigen::MatrixXd sum;   ///< D x N*M
    Eigen::MatrixXd sum2;  ///< D x N*M
  };
  [[nodiscard]] Accumulator make_accumulator() const;
  void accumulate(Accumulator& acc, int state, const Sequence& s,
                  const Eigen::Ref<const Eigen::VectorXd>& gamma) const;
  /// Re-estimates weights, means and variances (floored); a component with
  /// occupancy below kMinOccupancy keeps its parameters.
  void update(const Accumulator& acc);

  static constexpr double kMinOccupancy = 1e-3;

 private:
  [[nodiscard]] int index(int j, int m) const noexcept { return j * n_components_ + m; }
  void refresh_constants();
  // log w + normalising constant of each component, and 1/var.
  double component_log_density(int c, const Eigen::Ref<const Eigen::VectorXd>& x) const;

  int n_states_, n_components_, dims_;
  Eigen::MatrixXd weights_;    // M x N
  Eigen::MatrixXd means_;      // D x N*M
  Eigen::MatrixXd vars_;       // D x N*M
  Eigen::MatrixXd inv_vars_;   // D x N*M
  Eigen::VectorXd log_const_;  // N*M: log w - 0.5 (D log 2pi + sum log var)
  Eigen::VectorXd var_floor_;  // D
};

}  // namespace pbd::learning
