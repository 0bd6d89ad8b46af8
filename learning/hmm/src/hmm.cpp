#include "pbd/learning/hmm/hmm.hpp"

#include <cmath>
#include <string>

#include "pbd/api/error.hpp"

namespace pbd::learning {

namespace {

constexpr double kSumTolerance = 1e-6;

std::string at(const char* name, int i) {
  return std::string(name) + "[" + std::to_string(i) + "]";
}
std::string at(const char* name, int i, int j) {
  return std::string(name) + "[" + std::to_string(i) + "][" + std::to_string(j) + "]";
}

void check_prob(double v, const std::string& field) {
  if (!std::isfinite(v) || v < 0 || v > 1 + kSumTolerance) {
    throw api::InputError(field, std::to_string(v), "a probability in [0, 1]");
  }
}

double safe_log(double p) { return p > 0 ? std::log(p) : kLogZero; }

// The best path from Viterbi scores `delta` (T x N), back-pointers `psi` and
// the log exit probabilities; empty when no state can end the sequence.
ViterbiPath backtrack(const Eigen::MatrixXd& delta, const Eigen::MatrixXi& psi,
                      const Eigen::VectorXd& log_exit) {
  const Eigen::Index T = delta.rows();
  ViterbiPath path;
  int last = -1;
  for (Eigen::Index i = 0; i < delta.cols(); ++i) {
    const double v = delta(T - 1, i) + log_exit(i);
    if (v > path.log_prob) {
      path.log_prob = v;
      last = static_cast<int>(i);
    }
  }
  if (last < 0) return {};
  path.states.resize(static_cast<std::size_t>(T));
  for (Eigen::Index t = T - 1; t >= 0; --t) {
    path.states[static_cast<std::size_t>(t)] = last;
    last = psi(t, last);
  }
  return path;
}

}  // namespace

double log_sum_exp(const Eigen::Ref<const Eigen::VectorXd>& v) {
  if (v.size() == 0) return kLogZero;
  const double m = v.maxCoeff();
  if (m == kLogZero) return kLogZero;
  return m + std::log((v.array() - m).exp().sum());
}

void Transitions::validate() const {
  const int n = size();
  if (n < 1)
    throw api::InputError("transitions.initial", "size 0", "an HMM needs at least one state");
  if (a.rows() != n || a.cols() != n) {
    throw api::InputError("transitions.a",
                          std::to_string(a.rows()) + "x" + std::to_string(a.cols()),
                          "must be " + std::to_string(n) + "x" + std::to_string(n));
  }
  if (exit.size() != n) {
    throw api::InputError("transitions.exit", "size " + std::to_string(exit.size()),
                          "must have " + std::to_string(n) + " entries");
  }
  for (int i = 0; i < n; ++i) check_prob(initial(i), at("transitions.initial", i));
  if (std::abs(initial.sum() - 1) > kSumTolerance) {
    throw api::InputError("transitions.initial", std::to_string(initial.sum()), "must sum to 1");
  }
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) check_prob(a(i, j), at("transitions.a", i, j));
    check_prob(exit(i), at("transitions.exit", i));
    const double row = a.row(i).sum() + exit(i);
    if (std::abs(row - 1) > kSumTolerance) {
      throw api::InputError(at("transitions.a", i), std::to_string(row),
                            "row plus exit must sum to 1");
    }
  }
}

Transitions left_right(int n_states, int max_skip, double stay) {
  if (n_states < 1) throw api::InputError("n_states", std::to_string(n_states), "at least 1");
  if (max_skip < 0) throw api::InputError("max_skip", std::to_string(max_skip), "at least 0");
  if (!(stay > 0 && stay < 1)) throw api::InputError("stay", std::to_string(stay), "in (0, 1)");
  Transitions t;
  t.initial = Eigen::VectorXd::Zero(n_states);
  t.initial(0) = 1;
  t.a = Eigen::MatrixXd::Zero(n_states, n_states);
  t.exit = Eigen::VectorXd::Zero(n_states);
  const double move = (1 - stay) / (1 + max_skip);
  for (int i = 0; i < n_states; ++i) {
    t.a(i, i) = stay;
    for (int k = 1; k <= 1 + max_skip; ++k) {
      // Moving past the last state leaves the model.
      if (i + k < n_states) {
        t.a(i, i + k) += move;
      } else {
        t.exit(i) += move;
      }
    }
  }
  return t;
}

Transitions parallel_chains(int chains, int states_per_chain, double stay) {
  if (chains < 1) throw api::InputError("chains", std::to_string(chains), "at least 1");
  const Transitions one = left_right(states_per_chain, 0, stay);
  const Eigen::Index s = states_per_chain, n = chains * s;
  Transitions t;
  t.initial = Eigen::VectorXd::Zero(n);
  t.a = Eigen::MatrixXd::Zero(n, n);
  t.exit = Eigen::VectorXd::Zero(n);
  for (Eigen::Index c = 0; c < chains; ++c) {
    t.initial.segment(c * s, s) = one.initial / chains;
    t.a.block(c * s, c * s, s, s) = one.a;
    t.exit.segment(c * s, s) = one.exit;
  }
  return t;
}

TransitionGraph::TransitionGraph(const Transitions& t) : n_(t.size()) {
  t.validate();
  offsets_.reserve(static_cast<std::size_t>(n_) + 1);
  for (int j = 0; j < n_; ++j) {
    offsets_.push_back(static_cast<int>(from_.size()));
    for (int i = 0; i < n_; ++i) {
      if (t.a(i, j) > 0) {
        from_.push_back(i);
        prob_.push_back(t.a(i, j));
        log_prob_.push_back(std::log(t.a(i, j)));
      }
    }
  }
  offsets_.push_back(static_cast<int>(from_.size()));
  initial_ = t.initial;
  exit_ = t.exit;
  log_initial_ = t.initial.unaryExpr(&safe_log);
  log_exit_ = t.exit.unaryExpr(&safe_log);
}

void check_log_likelihoods(const TransitionGraph& graph, const Eigen::MatrixXd& log_b) {
  if (log_b.rows() == 0)
    throw api::InputError("observations", "empty", "a sequence needs at least one frame");
  if (log_b.cols() != graph.size()) {
    throw api::InputError("log_b", std::to_string(log_b.cols()) + " columns",
                          "must have one column per state (" + std::to_string(graph.size()) + ")");
  }
  for (Eigen::Index t = 0; t < log_b.rows(); ++t) {
    for (Eigen::Index j = 0; j < log_b.cols(); ++j) {
      const double v = log_b(t, j);
      if (std::isnan(v) || v == std::numeric_limits<double>::infinity()) {
        throw api::InputError(at("log_b", static_cast<int>(t), static_cast<int>(j)),
                              std::to_string(v), "a log-likelihood is finite or -inf");
      }
    }
  }
}

namespace {

// Scaled emission likelihoods: b(t, j) = exp(log_b(t, j) - offset(t)), with
// offset(t) the row maximum, so that a frame with tiny likelihoods (a
// Gaussian far from every state) does not underflow.
void scaled_emissions(const Eigen::MatrixXd& log_b, Workspace& ws) {
  const Eigen::Index T = log_b.rows();
  ws.offset.resize(T);
  ws.b.resize(T, log_b.cols());
  for (Eigen::Index t = 0; t < T; ++t) {
    const double m = log_b.row(t).maxCoeff();
    ws.offset(t) = m;
    if (m == kLogZero) {
      ws.b.row(t).setZero();
    } else {
      ws.b.row(t) = (log_b.row(t).array() - m).exp();
    }
  }
}

// Scaled forward pass over ws.b; fills ws.alpha and ws.scale (T + 1 entries,
// the last for the exit). Returns log P(O) or kLogZero.
double forward_scaled(const TransitionGraph& g, Workspace& ws) {
  const Eigen::Index T = ws.b.rows();
  const int n = g.size();
  ws.alpha.resize(T, n);
  ws.scale.resize(T + 1);
  const auto& from = g.from();
  const auto& prob = g.prob();
  double log_p = 0;
  for (Eigen::Index t = 0; t < T; ++t) {
    double c = 0;
    for (int j = 0; j < n; ++j) {
      double s = 0;
      if (t == 0) {
        s = g.initial()(j);
      } else {
        for (int k = g.begin(j); k < g.begin(j + 1); ++k)
          s += ws.alpha(t - 1, from[static_cast<std::size_t>(k)]) *
               prob[static_cast<std::size_t>(k)];
      }
      const double v = s * ws.b(t, j);
      ws.alpha(t, j) = v;
      c += v;
    }
    if (!(c > 0)) return kLogZero;
    ws.alpha.row(t) /= c;
    ws.scale(t) = c;
    log_p += std::log(c) + ws.offset(t);
  }
  const double c_exit = ws.alpha.row(T - 1).dot(g.exit().transpose());
  if (!(c_exit > 0)) return kLogZero;
  ws.scale(T) = c_exit;
  return log_p + std::log(c_exit);
}

}  // namespace

double forward(const TransitionGraph& graph, const Eigen::MatrixXd& log_b, Workspace& ws) {
  check_log_likelihoods(graph, log_b);
  scaled_emissions(log_b, ws);
  return forward_scaled(graph, ws);
}

double forward_backward(const TransitionGraph& graph, const Eigen::MatrixXd& log_b, Workspace& ws,
                        Posteriors& out) {
  check_log_likelihoods(graph, log_b);
  const Eigen::Index T = log_b.rows();
  const int n = graph.size();
  out.gamma.setZero(T, n);
  out.xi_sum.setZero(n, n);
  out.exit_post.setZero(n);
  scaled_emissions(log_b, ws);
  out.log_likelihood = forward_scaled(graph, ws);
  if (out.log_likelihood == kLogZero) return kLogZero;

  const auto& from = graph.from();
  const auto& prob = graph.prob();
  // Backward variables normalised to sum 1 per frame (their own scaling,
  // not the forward's c_t): with the forward scaling, beta of a state the
  // forward pass all but ruled out grows without bound on long sequences
  // and overflows, and inf * 0 poisons the posteriors. Posteriors are then
  // normalised per frame: gamma_t and xi_t each sum to 1 (exits happen only
  // after the last frame).
  ws.beta.resize(T, n);
  ws.edge.resize(from.size());
  ws.beta.row(T - 1) = graph.exit().transpose() / graph.exit().sum();
  for (Eigen::Index t = T - 2; t >= 0; --t) {
    ws.beta.row(t).setZero();
    double z = 0;
    for (int j = 0; j < n; ++j) {
      const double bj = ws.b(t + 1, j) * ws.beta(t + 1, j);
      for (int k = graph.begin(j); k < graph.begin(j + 1); ++k) {
        const int i = from[static_cast<std::size_t>(k)];
        const double p = prob[static_cast<std::size_t>(k)];
        ws.beta(t, i) += p * bj;
        const double x = ws.alpha(t, i) * p * bj;
        ws.edge[static_cast<std::size_t>(k)] = x;
        z += x;
      }
    }
    if (z > 0) {
      for (int j = 0; j < n; ++j) {
        for (int k = graph.begin(j); k < graph.begin(j + 1); ++k) {
          out.xi_sum(from[static_cast<std::size_t>(k)], j) +=
              ws.edge[static_cast<std::size_t>(k)] / z;
        }
      }
    }
    const double s = ws.beta.row(t).sum();
    if (s > 0) ws.beta.row(t) /= s;
  }
  for (Eigen::Index t = 0; t < T; ++t) {
    out.gamma.row(t) = ws.alpha.row(t).cwiseProduct(ws.beta.row(t));
    const double s = out.gamma.row(t).sum();
    if (s > 0) out.gamma.row(t) /= s;
  }
  out.exit_post = out.gamma.row(T - 1).transpose();
  return out.log_likelihood;
}

ViterbiPath viterbi(const TransitionGraph& graph, const Eigen::MatrixXd& log_b, Workspace& ws) {
  check_log_likelihoods(graph, log_b);
  const Eigen::Index T = log_b.rows();
  const int n = graph.size();
  ws.delta.resize(T, n);
  ws.psi.resize(T, n);
  const auto& from = graph.from();
  const auto& lp = graph.log_prob();
  for (int j = 0; j < n; ++j) {
    ws.delta(0, j) = graph.log_initial()(j) + log_b(0, j);
    ws.psi(0, j) = -1;
  }
  for (Eigen::Index t = 1; t < T; ++t) {
    for (int j = 0; j < n; ++j) {
      double best = kLogZero;
      int arg = -1;
      for (int k = graph.begin(j); k < graph.begin(j + 1); ++k) {
        const int i = from[static_cast<std::size_t>(k)];
        const double v = ws.delta(t - 1, i) + lp[static_cast<std::size_t>(k)];
        if (v > best) {
          best = v;
          arg = i;
        }
      }
      ws.delta(t, j) = best + log_b(t, j);
      ws.psi(t, j) = arg;
    }
  }
  return backtrack(ws.delta, ws.psi, graph.log_exit());
}

namespace reference {

double forward(const Transitions& t, const Eigen::MatrixXd& log_b) {
  const int n = t.size();
  const Eigen::Index T = log_b.rows();
  Eigen::VectorXd prev(n), cur(n), terms(n);
  for (int j = 0; j < n; ++j) prev(j) = safe_log(t.initial(j)) + log_b(0, j);
  for (Eigen::Index s = 1; s < T; ++s) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) terms(i) = prev(i) + safe_log(t.a(i, j));
      cur(j) = log_sum_exp(terms) + log_b(s, j);
    }
    prev = cur;
  }
  for (int i = 0; i < n; ++i) terms(i) = prev(i) + safe_log(t.exit(i));
  return log_sum_exp(terms);
}

ViterbiPath viterbi(const Transitions& t, const Eigen::MatrixXd& log_b) {
  const int n = t.size();
  const Eigen::Index T = log_b.rows();
  Eigen::MatrixXd delta(T, n);
  Eigen::MatrixXi psi(T, n);
  for (int j = 0; j < n; ++j) delta(0, j) = safe_log(t.initial(j)) + log_b(0, j);
  for (Eigen::Index s = 1; s < T; ++s) {
    for (int j = 0; j < n; ++j) {
      double best = kLogZero;
      int arg = -1;
      for (int i = 0; i < n; ++i) {
        const double v = delta(s - 1, i) + safe_log(t.a(i, j));
        if (v > best) {
          best = v;
          arg = i;
        }
      }
      delta(s, j) = best + log_b(s, j);
      psi(s, j) = arg;
    }
  }
  return backtrack(delta, psi, t.exit.unaryExpr(&safe_log));
}

}  // namespace reference

}  // namespace pbd::learning
