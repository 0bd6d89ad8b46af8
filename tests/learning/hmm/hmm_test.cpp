// The HMM core against brute force and the plain references, and Baum-Welch
// on data sampled from known models (seeded; training and held-out sets).

#include "pbd/learning/hmm/hmm.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>
#include "pbd/api/error.hpp"

#include "pbd/learning/gestures/spotter.hpp"
#include "pbd/learning/hmm/hmm_io.hpp"
#include "pbd/learning/hmm/training.hpp"

namespace pbd::learning {
namespace {

// A random dense HMM with exits: every path is possible.
Transitions random_transitions(int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.1, 1.0);
  Transitions t;
  t.initial.resize(n);
  t.a.resize(n, n);
  t.exit.resize(n);
  for (int i = 0; i < n; ++i) t.initial(i) = u(rng);
  t.initial /= t.initial.sum();
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) t.a(i, j) = u(rng);
    t.exit(i) = u(rng);
    const double s = t.a.row(i).sum() + t.exit(i);
    t.a.row(i) /= s;
    t.exit(i) /= s;
  }
  return t;
}

Eigen::MatrixXd random_log_b(int T, int n, std::mt19937_64& rng) {
  std::normal_distribution<double> g(-2.0, 1.5);
  Eigen::MatrixXd b(T, n);
  for (int t = 0; t < T; ++t)
    for (int j = 0; j < n; ++j) b(t, j) = g(rng);
  return b;
}

// Sum and max over all N^T state paths.
std::pair<double, double> brute_force(const Transitions& tr, const Eigen::MatrixXd& log_b) {
  const int n = tr.size();
  const int T = static_cast<int>(log_b.rows());
  std::vector<int> path(static_cast<std::size_t>(T), 0);
  double sum = 0;
  double best = 0;
  for (;;) {
    double p = tr.initial(path[0]) * std::exp(log_b(0, path[0]));
    for (int t = 1; t < T; ++t) p *= tr.a(path[t - 1], path[t]) * std::exp(log_b(t, path[t]));
    p *= tr.exit(path[static_cast<std::size_t>(T - 1)]);
    sum += p;
    best = std::max(best, p);
    int k = 0;
    while (k < T && ++path[static_cast<std::size_t>(k)] == n)
      path[static_cast<std::size_t>(k++)] = 0;
    if (k == T) break;
  }
  return {std::log(sum), std::log(best)};
}

TEST(Hmm, ForwardAndViterbiMatchBruteForceOnTinyModels) {
  std::mt19937_64 rng(7);
  Workspace ws;
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 2 + trial % 3;
    const int T = 1 + trial % 5;
    const Transitions tr = random_transitions(n, rng);
    const Eigen::MatrixXd log_b = random_log_b(T, n, rng);
    const auto [sum, best] = brute_force(tr, log_b);
    const TransitionGraph g(tr);
    EXPECT_NEAR(forward(g, log_b, ws), sum, 1e-9) << "trial " << trial;
    EXPECT_NEAR(reference::forward(tr, log_b), sum, 1e-9);
    const ViterbiPath v = viterbi(g, log_b, ws);
    EXPECT_NEAR(v.log_prob, best, 1e-9);
    EXPECT_EQ(v.states, reference::viterbi(tr, log_b).states);
  }
}

TEST(Hmm, OptimisedMatchesReferenceOnLongSequencesWithoutUnderflow) {
  std::mt19937_64 rng(11);
  const Transitions tr = left_right(6, 1, 0.7);
  // Very small likelihoods (log around -300 a frame) would underflow a
  // probability-space forward without per-frame scaling.
  Eigen::MatrixXd log_b = random_log_b(4000, 6, rng).array() - 300.0;
  Workspace ws;
  const TransitionGraph g(tr);
  const double fast = forward(g, log_b, ws);
  const double ref = reference::forward(tr, log_b);
  ASSERT_TRUE(std::isfinite(fast));
  EXPECT_NEAR(fast, ref, 1e-8 * std::abs(ref));
  const ViterbiPath v = viterbi(g, log_b, ws);
  const ViterbiPath r = reference::viterbi(tr, log_b);
  EXPECT_NEAR(v.log_prob, r.log_prob, 1e-8 * std::abs(r.log_prob));
  EXPECT_EQ(v.states, r.states);
}

TEST(Hmm, PosteriorsAreConsistent) {
  std::mt19937_64 rng(3);
  const Transitions tr = random_transitions(4, rng);
  const Eigen::MatrixXd log_b = random_log_b(30, 4, rng);
  Workspace ws;
  Posteriors p;
  const TransitionGraph g(tr);
  const double ll = forward_backward(g, log_b, ws, p);
  EXPECT_NEAR(ll, reference::forward(tr, log_b), 1e-9);
  for (int t = 0; t < 30; ++t) EXPECT_NEAR(p.gamma.row(t).sum(), 1.0, 1e-9);
  // Expected transitions out of i plus the exit equal the expected visits of i.
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(p.xi_sum.row(i).sum() + p.exit_post(i), p.gamma.col(i).sum(), 1e-9);
  }
}

TEST(Hmm, PosteriorsStayFiniteWhenAStateIsRuledOutForLong) {
  // State 2 of an ergodic model is a million times less likely than the
  // others on every frame of a long sequence: its backward variable, scaled
  // by the forward pass's factors, would grow without bound and overflow.
  std::mt19937_64 rng(8);
  const Transitions tr = random_transitions(3, rng);
  Eigen::MatrixXd log_b = random_log_b(6000, 3, rng);
  log_b.col(2).array() -= 14.0;
  Workspace ws;
  Posteriors p;
  const TransitionGraph g(tr);
  const double ll = forward_backward(g, log_b, ws, p);
  EXPECT_NEAR(ll, reference::forward(tr, log_b), 1e-7 * std::abs(ll));
  ASSERT_TRUE(p.gamma.allFinite());
  ASSERT_TRUE(p.xi_sum.allFinite());
  for (int t = 0; t < 6000; t += 500) EXPECT_NEAR(p.gamma.row(t).sum(), 1.0, 1e-9);
}

TEST(Hmm, LeftRightTopologyAndImpossibleSequences) {
  const Transitions t = left_right(5, 0, 0.6);
  EXPECT_DOUBLE_EQ(t.initial(0), 1.0);
  EXPECT_DOUBLE_EQ(t.a(0, 1), 0.4);
  EXPECT_DOUBLE_EQ(t.a(0, 2), 0.0);
  EXPECT_DOUBLE_EQ(t.exit(4), 0.4);
  const Transitions s = left_right(5, 1, 0.6);
  EXPECT_DOUBLE_EQ(s.a(0, 2), 0.2);
  EXPECT_DOUBLE_EQ(s.exit(3), 0.2);
  EXPECT_DOUBLE_EQ(s.exit(4), 0.4);
  // Five states without skips need at least five frames.
  Workspace ws;
  const TransitionGraph g(t);
  EXPECT_EQ(forward(g, Eigen::MatrixXd::Zero(4, 5), ws), kLogZero);
  EXPECT_TRUE(viterbi(g, Eigen::MatrixXd::Zero(4, 5), ws).states.empty());
  EXPECT_TRUE(std::isfinite(forward(g, Eigen::MatrixXd::Zero(5, 5), ws)));
}

TEST(Hmm, BadInputIsATypedErrorNamingTheField) {
  Transitions t = left_right(3);
  t.a(1, 1) = 0.9;  // row no longer sums to 1
  try {
    TransitionGraph g(t);
    FAIL();
  } catch (const api::InputError& e) {
    EXPECT_EQ(e.field(), "transitions.a[1]");
  }
  const TransitionGraph g(left_right(3));
  Workspace ws;
  Eigen::MatrixXd bad = Eigen::MatrixXd::Zero(4, 3);
  bad(2, 1) = std::nan("");
  EXPECT_THROW((void)forward(g, bad, ws), api::InputError);
  EXPECT_THROW((void)forward(g, Eigen::MatrixXd::Zero(4, 2), ws), api::InputError);
  EXPECT_THROW((void)forward(g, Eigen::MatrixXd::Zero(0, 3), ws), api::InputError);

  DiagGmmEmission e(2, 1, 3);
  Eigen::MatrixXd frames = Eigen::MatrixXd::Zero(3, 5);
  frames(1, 4) = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd out;
  try {
    e.log_likelihoods(frames, out);
    FAIL();
  } catch (const api::InputError& err) {
    EXPECT_EQ(err.field(), "observations[4][1]");
  }
  EXPECT_THROW(e.log_likelihoods(Eigen::MatrixXd::Zero(2, 5), out), api::InputError);
  DiscreteEmission d(2, 4);
  try {
    d.log_likelihoods({0, 1, 4}, out);
    FAIL();
  } catch (const api::InputError& err) {
    EXPECT_EQ(err.field(), "observations[2]");
  }
  EXPECT_THROW(d.log_likelihoods({}, out), api::InputError);
}

// ---------------------------------------------------------------- training

// Samples one sequence from a discrete HMM (until it exits).
std::vector<int> sample(const Hmm<DiscreteEmission>& m, std::mt19937_64& rng) {
  const auto pick = [&rng](const Eigen::VectorXd& p) {
    std::discrete_distribution<int> d(p.data(), p.data() + p.size());
    return d(rng);
  };
  std::vector<int> out;
  int s = pick(m.transitions.initial);
  for (;;) {
    out.push_back(pick(m.emission.prob().row(s).transpose()));
    Eigen::VectorXd next(m.transitions.size() + 1);
    next << m.transitions.a.row(s).transpose(), m.transitions.exit(s);
    const int n = pick(next);
    if (n == m.transitions.size()) return out;
    s = n;
  }
}

Hmm<DiscreteEmission> known_discrete() {
  Eigen::MatrixXd b(3, 4);
  b << 0.7, 0.1, 0.1, 0.1,  //
      0.1, 0.7, 0.1, 0.1,   //
      0.05, 0.05, 0.2, 0.7;
  return {left_right(3, 0, 0.8), DiscreteEmission(b)};
}

double per_frame(const Hmm<DiscreteEmission>& m, const std::vector<std::vector<int>>& data) {
  double ll = 0, frames = 0;
  for (const auto& s : data) {
    ll += log_likelihood(m, s);
    frames += static_cast<double>(s.size());
  }
  return ll / frames;
}

TEST(BaumWelch, NeverLowersTheLikelihood) {
  std::mt19937_64 rng(5);
  const auto truth = known_discrete();
  std::vector<std::vector<int>> data;
  for (int i = 0; i < 50; ++i) data.push_back(sample(truth, rng));
  // Start far from the truth: ergodic transitions, perturbed uniform emissions.
  Hmm<DiscreteEmission> m{random_transitions(3, rng), DiscreteEmission(3, 4)};
  m.emission.perturb(rng, 0.3);
  const TrainingReport r = baum_welch(m, data, {.max_iterations = 40, .tolerance = 0});
  ASSERT_GE(r.log_likelihood.size(), 2u);
  for (std::size_t i = 1; i < r.log_likelihood.size(); ++i) {
    EXPECT_GE(r.log_likelihood[i],
              r.log_likelihood[i - 1] - 1e-9 * std::abs(r.log_likelihood[i - 1]))
        << "iteration " << i;
  }
  EXPECT_GT(r.log_likelihood.back(), r.log_likelihood.front());
}

TEST(BaumWelch, RecoversAKnownDiscreteModel) {
  std::mt19937_64 rng(42);
  const auto truth = known_discrete();
  std::vector<std::vector<int>> train, held_out;
  for (int i = 0; i < 400; ++i) train.push_back(sample(truth, rng));
  for (int i = 0; i < 200; ++i) held_out.push_back(sample(truth, rng));
  Hmm<DiscreteEmission> m{left_right(3, 0, 0.5), DiscreteEmission(3, 4)};
  m.emission.perturb(rng, 0.2);
  const TrainingReport r = baum_welch(m, train, {.max_iterations = 100, .tolerance = 1e-7});
  EXPECT_EQ(r.skipped, 0);
  EXPECT_LT((m.emission.prob() - truth.emission.prob()).cwiseAbs().maxCoeff(), 0.05)
      << m.emission.prob();
  EXPECT_LT((m.transitions.a - truth.transitions.a).cwiseAbs().maxCoeff(), 0.05) << m.transitions.a;
  // On held-out data the trained model is as good as the truth.
  EXPECT_NEAR(per_frame(m, held_out), per_frame(truth, held_out), 0.01);
}

// A 1-D Gaussian left-right model with per-state means.
Eigen::MatrixXd sample_gaussian_chain(const std::vector<double>& means, double sd,
                                      int frames_per_state, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, sd);
  std::uniform_int_distribution<int> len(frames_per_state / 2, frames_per_state * 3 / 2);
  std::vector<double> x;
  for (double mu : means) {
    const int n = len(rng);
    for (int i = 0; i < n; ++i) x.push_back(mu + g(rng));
  }
  return Eigen::Map<Eigen::MatrixXd>(x.data(), 1, static_cast<Eigen::Index>(x.size()));
}

TEST(BaumWelch, EmbeddedTrainingSeparatesSharedPrimitives) {
  // Primitive A has states at (-3, -1), B at (1, 3). Utterances are labelled
  // only with the primitive order; training starts both from the same flat
  // model and must find which frames belong to which primitive.
  std::mt19937_64 rng(9);
  const std::vector<std::vector<int>> orders = {{0, 1}, {1, 0}, {0, 1, 0}, {1, 1, 0}};
  const std::vector<std::vector<double>> means = {{-3, -1}, {1, 3}};
  std::vector<Eigen::MatrixXd> seqs;
  std::vector<std::vector<int>> labels;
  for (int i = 0; i < 80; ++i) {
    const auto& order = orders[static_cast<std::size_t>(i) % orders.size()];
    std::vector<double> chain;
    for (int p : order)
      chain.insert(chain.end(), means[static_cast<std::size_t>(p)].begin(),
                   means[static_cast<std::size_t>(p)].end());
    seqs.push_back(sample_gaussian_chain(chain, 0.4, 12, rng));
    labels.push_back(order);
  }
  DiagGmmEmission flat(2, 1, 1);
  flat.init_uniform_segmentation(seqs);
  std::vector<Hmm<DiagGmmEmission>> models = {{left_right(2, 0, 0.9), flat},
                                              {left_right(2, 0, 0.9), flat}};
  // Break the symmetry of the two identical starts as a flat start with
  // seeded noise would.
  models[0].emission.set_component(0, 0, 1.0, Eigen::VectorXd::Constant(1, -0.5),
                                   models[0].emission.variance(0, 0));
  models[1].emission.set_component(0, 0, 1.0, Eigen::VectorXd::Constant(1, 0.5),
                                   models[1].emission.variance(0, 0));
  std::vector<LabeledSequence<DiagGmmEmission>> data;
  for (std::size_t i = 0; i < seqs.size(); ++i) data.push_back({&seqs[i], labels[i]});
  const TrainingReport r = train_embedded(models, data, {.max_iterations = 50, .tolerance = 1e-6});
  EXPECT_EQ(r.skipped, 0);
  for (std::size_t i = 1; i < r.log_likelihood.size(); ++i)
    EXPECT_GE(r.log_likelihood[i], r.log_likelihood[i - 1] - 1e-6);
  for (int p = 0; p < 2; ++p) {
    for (int s = 0; s < 2; ++s) {
      EXPECT_NEAR(models[static_cast<std::size_t>(p)].emission.mean(s, 0)(0),
                  means[static_cast<std::size_t>(p)][static_cast<std::size_t>(s)], 0.15)
          << "primitive " << p << " state " << s;
    }
  }
}

TEST(BaumWelch, ParallelChainsLearnWhichKindOfSequenceIsWhich) {
  // Two kinds of 2-state sequences, 70 % of kind A (-3 then -1) and 30 % of
  // kind B (2 then 4), go through one model of two parallel chains. Started
  // from a rough split (kind by the sign of the first frame, as a
  // clustering would give), training must put each kind in its own chain
  // and learn how often each chain is entered.
  const Transitions t = parallel_chains(2, 2, 0.8);
  EXPECT_DOUBLE_EQ(t.initial(0), 0.5);
  EXPECT_DOUBLE_EQ(t.initial(1), 0.0);
  EXPECT_DOUBLE_EQ(t.initial(2), 0.5);
  EXPECT_DOUBLE_EQ(t.a(1, 2), 0.0);  // no way from one chain into the other
  EXPECT_DOUBLE_EQ(t.exit(1), 0.2);
  EXPECT_DOUBLE_EQ(t.exit(2), 0.0);
  EXPECT_NO_THROW(t.validate());

  std::mt19937_64 rng(21);
  std::bernoulli_distribution kind_b(0.3);
  std::vector<Eigen::MatrixXd> seqs;
  std::vector<std::vector<int>> start(0);
  for (int i = 0; i < 200; ++i) {
    seqs.push_back(kind_b(rng) ? sample_gaussian_chain({2, 4}, 0.5, 10, rng)
                               : sample_gaussian_chain({-3, -1}, 0.5, 10, rng));
    const auto T = seqs.back().cols();
    const int chain = seqs.back()(0, 0) > 0 ? 1 : 0;
    std::vector<int> states(static_cast<std::size_t>(T));
    for (Eigen::Index k = 0; k < T; ++k)
      states[static_cast<std::size_t>(k)] = 2 * chain + (2 * k >= T ? 1 : 0);
    start.push_back(states);
  }
  DiagGmmEmission e(4, 1, 1);
  e.init_segmentation(seqs, start);
  Hmm<DiagGmmEmission> model{t, e};
  const TrainingReport r = baum_welch(model, seqs, {.max_iterations = 30, .tolerance = 1e-7});
  for (std::size_t i = 1; i < r.log_likelihood.size(); ++i)
    EXPECT_GE(r.log_likelihood[i], r.log_likelihood[i - 1] - 1e-6);
  const std::array<double, 4> want = {-3, -1, 2, 4};
  for (int j = 0; j < 4; ++j)
    EXPECT_NEAR(model.emission.mean(j, 0)(0), want[static_cast<std::size_t>(j)], 0.15)
        << "state " << j;
  EXPECT_NEAR(model.transitions.initial(2), 0.3, 0.08);
  EXPECT_NEAR(model.transitions.initial(0) + model.transitions.initial(2), 1.0, 1e-9);

  // A start that does not fit the data is named.
  start[3].pop_back();
  EXPECT_THROW(e.init_segmentation(seqs, start), api::InputError);
  start[3].push_back(4);
  try {
    e.init_segmentation(seqs, start);
    FAIL();
  } catch (const api::InputError& err) {
    EXPECT_NE(std::string(err.what()).find("states[3]"), std::string::npos) << err.what();
  }
  EXPECT_THROW(parallel_chains(0, 2), api::InputError);
}

TEST(BaumWelch, TooShortUtterancesAreSkippedNotFatal) {
  std::mt19937_64 rng(1);
  Hmm<DiscreteEmission> m{left_right(5), DiscreteEmission(5, 3)};
  std::vector<std::vector<int>> data = {{0, 1, 2, 0, 1, 2}, {0, 1}};
  const TrainingReport r = baum_welch(m, data, {.max_iterations = 3});
  EXPECT_EQ(r.skipped, 1);
  EXPECT_TRUE(std::isfinite(r.log_likelihood.back()));
}

// ---------------------------------------------------------------- files

class HmmFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("pbd-hmm-test-" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(HmmFiles, RoundTripKeepsEveryParameter) {
  std::mt19937_64 rng(2);
  DiagGmmEmission e(3, 2, 4);
  std::normal_distribution<double> g;
  for (int j = 0; j < 3; ++j)
    for (int m = 0; m < 2; ++m)
      e.set_component(j, m, 0.5, Eigen::VectorXd::NullaryExpr(4, [&] { return g(rng); }),
                      Eigen::VectorXd::NullaryExpr(4, [&] { return 0.5 + std::abs(g(rng)); }));
  const std::vector<NamedHmm<DiagGmmEmission>> models = {{"cls", {left_right(3, 1), e}}};
  save_models(dir_ / "m.json", models);
  const auto back = load_gmm_models(dir_ / "m.json");
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].name, "cls");
  EXPECT_EQ(back[0].model.transitions.a, models[0].model.transitions.a);
  const Eigen::MatrixXd x = Eigen::MatrixXd::Random(4, 10);
  EXPECT_DOUBLE_EQ(log_likelihood(back[0].model, x), log_likelihood(models[0].model, x));

  const std::vector<NamedHmm<DiscreteEmission>> d = {{"grasp", known_discrete()}};
  save_models(dir_ / "d.json", d);
  EXPECT_EQ(load_discrete_models(dir_ / "d.json")[0].model.emission.prob(),
            d[0].model.emission.prob());
}

ModelFormatError load_error(const std::filesystem::path& p, bool gmm) {
  try {
    if (gmm) {
      (void)load_gmm_models(p);
    } else {
      (void)load_discrete_models(p);
    }
  } catch (const ModelFormatError& e) {
    return e;
  }
  ADD_FAILURE() << "no ModelFormatError for " << p;
  return ModelFormatError("", "", "");
}

TEST_F(HmmFiles, WrongVersionKindOrContentIsRefusedByName) {
  save_models(dir_ / "d.json", std::vector<NamedHmm<DiscreteEmission>>{{"g", known_discrete()}});
  std::ifstream in(dir_ / "d.json");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto write = [&](const std::string& name, std::string body) {
    std::ofstream(dir_ / name) << body;
    return dir_ / name;
  };
  std::string v2 = text;
  v2.replace(v2.find("\"version\": 1"), 12, "\"version\": 2");
  EXPECT_EQ(load_error(write("v2.json", v2), false).field(), "version");
  EXPECT_EQ(load_error(dir_ / "d.json", true).field(), "emission");
  EXPECT_EQ(load_error(write("junk.json", "{not json"), false).field(), "path");
  EXPECT_EQ(load_error(dir_ / "missing.json", false).field(), "path");
  EXPECT_EQ(load_error(write("other.json", "{\"format\": \"x\"}"), false).field(), "format");
  std::string bad_row = text;
  bad_row.replace(bad_row.find("0.8"), 3, "0.9");  // a(0,0): the row no longer sums to 1
  EXPECT_EQ(load_error(write("row.json", bad_row), false).field(), "models[0].transitions.a[0]");
}

// A spotter file keeps the network options with the primitives; a plain
// model file reads with default options; a bad network member is refused
// by name.
TEST_F(HmmFiles, SpotterFileKeepsNetworkOptions) {
  DiagGmmEmission e(2, 1, 3);
  e.set_component(0, 0, 1.0, Eigen::VectorXd::Zero(3), Eigen::VectorXd::Ones(3));
  e.set_component(1, 0, 1.0, Eigen::VectorXd::Ones(3), Eigen::VectorXd::Ones(3));
  SpotterModel m;
  m.primitives = {{"cls", {left_right(2, 1), e}}};
  m.network.gesture_log_prior = -2.5;
  m.network.log_end = -7;
  m.network.boundaries.start_s[2] = -0.125;
  m.network.boundaries.end_s[4] = 0.0625;
  save_spotter(dir_ / "s.json", m);
  const auto back = load_spotter(dir_ / "s.json");
  ASSERT_EQ(back.primitives.size(), 1u);
  EXPECT_EQ(back.primitives[0].name, "cls");
  EXPECT_EQ(back.network.gesture_log_prior, -2.5);
  EXPECT_EQ(back.network.log_end, -7);
  EXPECT_EQ(back.network.boundaries.start_s, m.network.boundaries.start_s);
  EXPECT_EQ(back.network.boundaries.end_s, m.network.boundaries.end_s);

  save_models(dir_ / "plain.json", m.primitives);
  const auto plain = load_spotter(dir_ / "plain.json");
  EXPECT_EQ(plain.network.gesture_log_prior, NetworkOptions{}.gesture_log_prior);
  EXPECT_EQ(plain.network.boundaries.start_s, NetworkOptions{}.boundaries.start_s);

  nlohmann::json j;
  {
    std::ifstream f(dir_ / "s.json");
    j = nlohmann::json::parse(f);
  }
  j["network"]["boundaries"]["start_s"][3] = "late";
  {
    std::ofstream f(dir_ / "bad.json");
    f << j.dump();
  }
  try {
    (void)load_spotter(dir_ / "bad.json");
    FAIL() << "a bad boundary shift was accepted";
  } catch (const ModelFormatError& err) {
    EXPECT_EQ(err.field(), "network.boundaries.start_s[3]");
  }
}

}  // namespace
}  // namespace pbd::learning
