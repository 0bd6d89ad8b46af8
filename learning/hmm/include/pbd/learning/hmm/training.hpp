#pragma once

// Baum-Welch training of HMMs, alone or embedded: a training utterance is
// labelled with the sequence of models it contains (e.g. "cls forw opn"),
// the models are concatenated into one composite HMM for that utterance,
// and the statistics gathered on the composite go back to the shared models
// (as HTK's HERest does), so that gestures share their primitives.

#include <string>
#include <vector>

#include "pbd/learning/hmm/emissions.hpp"
#include "pbd/learning/hmm/hmm.hpp"

namespace pbd::learning {

/// An HMM: transition structure and emission model of the same N states.
template <class E>
struct Hmm {
  Transitions transitions;
  E emission;
};

/// One training utterance for embedded training.
template <class E>
struct LabeledSequence {
  const typename E::Sequence* observations;  ///< not owned; must outlive training
  std::vector<int> models;                   ///< indices into the model list, in order
};

/// Stopping rule and what to re-estimate.
struct TrainingOptions {
  int max_iterations = 20;  ///< at most this many EM iterations
  double tolerance = 1e-4;  ///< stop when the log-likelihood per frame improves less
  bool update_transitions = true;
};

/// What training did.
struct TrainingReport {
  /// Total log-likelihood of the usable data before each iteration's update
  /// (non-decreasing: EM never lowers it), plus the final one.
  std::vector<double> log_likelihood;
  int iterations = 0;
  /// Utterances impossible under the models (e.g. shorter than the chain of
  /// their left-right models) in the last pass; they contribute nothing.
  int skipped = 0;
  bool converged = false;
};

/// Several models concatenated in order: state c of the composite is state
/// `state[c]` of model `model[c]`, in segment `segment[c]` of the label list.
struct Composite {
  Transitions transitions;
  std::vector<int> model;
  std::vector<int> state;
  std::vector<int> segment;
};

/// Concatenates `parts` (model ids `ids`): each part's exit leads into the
/// next part's entry. Throws api::InputError for an empty list.
Composite concatenate(const std::vector<const Transitions*>& parts, const std::vector<int>& ids);

/// Embedded Baum-Welch over `data`, updating `models` in place. Throws
/// api::InputError for a label naming no model, a model whose emission has a
/// different state count than its transitions, or bad observations.
template <class E>
TrainingReport train_embedded(std::vector<Hmm<E>>& models,
                              const std::vector<LabeledSequence<E>>& data,
                              const TrainingOptions& options = {});

/// Plain Baum-Welch of one model over many sequences.
template <class E>
TrainingReport baum_welch(Hmm<E>& model, const std::vector<typename E::Sequence>& data,
                          const TrainingOptions& options = {});

/// log P(O | model).
template <class E>
double log_likelihood(const Hmm<E>& model, const typename E::Sequence& observations);

extern template TrainingReport train_embedded(std::vector<Hmm<DiscreteEmission>>&,
                                              const std::vector<LabeledSequence<DiscreteEmission>>&,
                                              const TrainingOptions&);
extern template TrainingReport train_embedded(std::vector<Hmm<DiagGmmEmission>>&,
                                              const std::vector<LabeledSequence<DiagGmmEmission>>&,
                                              const TrainingOptions&);
extern template TrainingReport baum_welch(Hmm<DiscreteEmission>&,
                                          const std::vector<DiscreteEmission::Sequence>&,
                                          const TrainingOptions&);
extern template TrainingReport baum_welch(Hmm<DiagGmmEmission>&,
                                          const std::vector<DiagGmmEmission::Sequence>&,
                                          const TrainingOptions&);
extern template double log_likelihood(const Hmm<DiscreteEmission>&,
                                      const DiscreteEmission::Sequence&);
extern template double log_likelihood(const Hmm<DiagGmmEmission>&,
                                      const DiagGmmEmission::Sequence&);

}  // namespace pbd::learning
