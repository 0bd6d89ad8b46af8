#include "pbd/learning/hmm/training.hpp"

#include <cmath>
#include <map>

#include "pbd/api/error.hpp"

namespace pbd::learning {

Composite concatenate(const std::vector<const Transitions*>& parts, const std::vector<int>& ids) {
  if (parts.empty())
    throw api::InputError("models", "empty", "an utterance needs at least one model label");
  int n = 0;
  for (const auto* p : parts) n += p->size();
  Composite c;
  c.transitions.initial = Eigen::VectorXd::Zero(n);
  c.transitions.a = Eigen::MatrixXd::Zero(n, n);
  c.transitions.exit = Eigen::VectorXd::Zero(n);
  int base = 0;
  for (std::size_t s = 0; s < parts.size(); ++s) {
    const Transitions& t = *parts[s];
    const int k = t.size();
    c.transitions.a.block(base, base, k, k) = t.a;
    if (s == 0) c.transitions.initial.segment(0, k) = t.initial;
    if (s + 1 < parts.size()) {
      const Transitions& next = *parts[s + 1];
      // Leaving part s enters part s+1: exit(i) * initial(j).
      c.transitions.a.block(base, base + k, k, next.size()) = t.exit * next.initial.transpose();
    } else {
      c.transitions.exit.segment(base, k) = t.exit;
    }
    for (int i = 0; i < k; ++i) {
      c.model.push_back(ids[s]);
      c.state.push_back(i);
      c.segment.push_back(static_cast<int>(s));
    }
    base += k;
  }
  return c;
}

namespace {

template <class E>
struct Stats {
  typename E::Accumulator emission;
  Eigen::MatrixXd a;      // N x N expected transitions
  Eigen::VectorXd exit;   // N expected exits
  Eigen::VectorXd entry;  // N expected entries
};

template <class E>
void check_models(const std::vector<Hmm<E>>& models) {
  for (std::size_t m = 0; m < models.size(); ++m) {
    models[m].transitions.validate();
    if (models[m].emission.states() != models[m].transitions.size()) {
      throw api::InputError(
          "models[" + std::to_string(m) + "].emission",
          std::to_string(models[m].emission.states()) + " states",
          "must match the transitions' " + std::to_string(models[m].transitions.size()));
    }
  }
}

// One E-step pass over `data`: returns the total log-likelihood, counts
// impossible utterances in `skipped`, fills `stats`.
template <class E>
double e_step(const std::vector<Hmm<E>>& models, const std::vector<LabeledSequence<E>>& data,
              std::vector<Stats<E>>& stats, int& skipped) {
  stats.clear();
  for (const auto& m : models) {
    const int n = m.transitions.size();
    stats.push_back({m.emission.make_accumulator(), Eigen::MatrixXd::Zero(n, n),
                     Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(n)});
  }
  skipped = 0;
  double total = 0;
  Workspace ws;
  Posteriors post;
  std::map<int, Eigen::MatrixXd> per_model;
  Eigen::MatrixXd log_b;
  for (std::size_t u = 0; u < data.size(); ++u) {
    const auto& utt = data[u];
    std::vector<const Transitions*> parts;
    for (int id : utt.models) {
      if (id < 0 || id >= static_cast<int>(models.size())) {
        throw api::InputError("data[" + std::to_string(u) + "].models", std::to_string(id),
                              "must name one of the " + std::to_string(models.size()) + " models");
      }
      parts.push_back(&models[static_cast<std::size_t>(id)].transitions);
    }
    const Composite comp = concatenate(parts, utt.models);
    const TransitionGraph graph(comp.transitions);
    per_model.clear();
    for (int id : utt.models) {
      if (per_model.count(id) == 0) {
        models[static_cast<std::size_t>(id)].emission.log_likelihoods(*utt.observations,
                                                                      per_model[id]);
      }
    }
    const auto T = static_cast<Eigen::Index>(E::length(*utt.observations));
    log_b.resize(T, graph.size());
    for (int c = 0; c < graph.size(); ++c) {
      log_b.col(c) = per_model[comp.model[static_cast<std::size_t>(c)]].col(
          comp.state[static_cast<std::size_t>(c)]);
    }
    const double ll = forward_backward(graph, log_b, ws, post);
    if (ll == kLogZero) {
      ++skipped;
      continue;
    }
    total += ll;
    const int nc = graph.size();
    for (int i = 0; i < nc; ++i) {
      const auto mi = static_cast<std::size_t>(comp.model[static_cast<std::size_t>(i)]);
      const int li = comp.state[static_cast<std::size_t>(i)];
      for (int j = 0; j < nc; ++j) {
        const double x = post.xi_sum(i, j);
        if (x <= 0) continue;
        const auto mj = static_cast<std::size_t>(comp.model[static_cast<std::size_t>(j)]);
        const int lj = comp.state[static_cast<std::size_t>(j)];
        if (comp.segment[static_cast<std::size_t>(i)] ==
            comp.segment[static_cast<std::size_t>(j)]) {
          stats[mi].a(li, lj) += x;
        } else {
          stats[mi].exit(li) += x;
          stats[mj].entry(lj) += x;
        }
      }
      stats[mi].entry(li) += post.gamma(0, i);  // zero outside the first segment
      stats[mi].exit(li) += post.exit_post(i);  // zero outside the last segment
      models[mi].emission.accumulate(stats[mi].emission, li, *utt.observations, post.gamma.col(i));
    }
  }
  return total;
}

template <class E>
void m_step(std::vector<Hmm<E>>& models, const std::vector<Stats<E>>& stats,
            bool update_transitions) {
  for (std::size_t m = 0; m < models.size(); ++m) {
    const Stats<E>& s = stats[m];
    Transitions& t = models[m].transitions;
    if (update_transitions) {
      for (int i = 0; i < t.size(); ++i) {
        const double d = s.a.row(i).sum() + s.exit(i);
        if (!(d > 0)) continue;  // never visited: keep the old row
        t.a.row(i) = s.a.row(i) / d;
        t.exit(i) = s.exit(i) / d;
      }
      const double e = s.entry.sum();
      if (e > 0) t.initial = s.entry / e;
    }
    models[m].emission.update(s.emission);
  }
}

}  // namespace

template <class E>
TrainingReport train_embedded(std::vector<Hmm<E>>& models,
                              const std::vector<LabeledSequence<E>>& data,
                              const TrainingOptions& options) {
  check_models(models);
  if (data.empty()) throw api::InputError("data", "empty", "training needs at least one utterance");
  double frames = 0;
  for (const auto& u : data) frames += static_cast<double>(E::length(*u.observations));
  TrainingReport report;
  std::vector<Stats<E>> stats;
  for (int it = 0; it < options.max_iterations; ++it) {
    const double ll = e_step(models, data, stats, report.skipped);
    if (!report.log_likelihood.empty() &&
        (ll - report.log_likelihood.back()) / frames < options.tolerance) {
      report.log_likelihood.push_back(ll);
      report.converged = true;
      break;
    }
    report.log_likelihood.push_back(ll);
    m_step(models, stats, options.update_transitions);
    ++report.iterations;
  }
  if (!report.converged) {
    report.log_likelihood.push_back(e_step(models, data, stats, report.skipped));
  }
  return report;
}

template <class E>
TrainingReport baum_welch(Hmm<E>& model, const std::vector<typename E::Sequence>& data,
                          const TrainingOptions& options) {
  std::vector<Hmm<E>> models{model};
  std::vector<LabeledSequence<E>> labelled;
  labelled.reserve(data.size());
  for (const auto& seq : data) labelled.push_back({&seq, {0}});
  TrainingReport r = train_embedded(models, labelled, options);
  model = std::move(models[0]);
  return r;
}

template <class E>
double log_likelihood(const Hmm<E>& model, const typename E::Sequence& observations) {
  const TransitionGraph graph(model.transitions);
  Eigen::MatrixXd log_b;
  model.emission.log_likelihoods(observations, log_b);
  Workspace ws;
  return forward(graph, log_b, ws);
}

template TrainingReport train_embedded(std::vector<Hmm<DiscreteEmission>>&,
                                       const std::vector<LabeledSequence<DiscreteEmission>>&,
                                       const TrainingOptions&);
template TrainingReport train_embedded(std::vector<Hmm<DiagGmmEmission>>&,
                                       const std::vector<LabeledSequence<DiagGmmEmission>>&,
                                       const TrainingOptions&);
template TrainingReport baum_welch(Hmm<DiscreteEmission>&,
                                   const std::vector<DiscreteEmission::Sequence>&,
                                   const TrainingOptions&);
template TrainingReport baum_welch(Hmm<DiagGmmEmission>&,
                                   const std::vector<DiagGmmEmission::Sequence>&,
                                   const TrainingOptions&);
template double log_likelihood(const Hmm<DiscreteEmission>&, const DiscreteEmission::Sequence&);
template double log_likelihood(const Hmm<DiagGmmEmission>&, const DiagGmmEmission::Sequence&);

}  // namespace pbd::learning
