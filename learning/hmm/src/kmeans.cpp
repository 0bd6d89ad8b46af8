#include "pbd/learning/hmm/kmeans.hpp"

#include <limits>
#include <random>
#include <string>

#include "pbd/api/error.hpp"

namespace pbd::learning {

KMeans::KMeans(Eigen::MatrixXd centres) : centres_(std::move(centres)) {
  if (centres_.cols() < 1 || centres_.rows() < 1 || !centres_.allFinite()) {
    throw api::InputError("centres",
                          std::to_string(centres_.rows()) + "x" + std::to_string(centres_.cols()),
                          "need at least one finite centre");
  }
}

KMeans KMeans::fit(const Eigen::MatrixXd& points, int k, std::uint64_t seed, int max_iterations) {
  const Eigen::Index n = points.cols();
  if (k < 1) throw api::InputError("k", std::to_string(k), "at least 1");
  if (n < k)
    throw api::InputError("points", std::to_string(n),
                          "need at least k = " + std::to_string(k) + " points");
  if (!points.allFinite()) throw api::InputError("points", "non-finite", "all values finite");
  std::mt19937_64 rng(seed);
  Eigen::MatrixXd c(points.rows(), k);
  // k-means++: each next centre drawn with probability proportional to the
  // squared distance to the nearest centre so far.
  std::uniform_int_distribution<Eigen::Index> first(0, n - 1);
  c.col(0) = points.col(first(rng));
  Eigen::VectorXd d2 = (points.colwise() - c.col(0)).colwise().squaredNorm().transpose();
  for (int j = 1; j < k; ++j) {
    std::discrete_distribution<Eigen::Index> pick(d2.data(), d2.data() + d2.size());
    c.col(j) = points.col(d2.sum() > 0 ? pick(rng) : first(rng));
    d2 = d2.cwiseMin((points.colwise() - c.col(j)).colwise().squaredNorm().transpose());
  }
  std::vector<int> assign(static_cast<std::size_t>(n), -1);
  KMeans km(c);
  for (int it = 0; it < max_iterations; ++it) {
    bool changed = false;
    for (Eigen::Index p = 0; p < n; ++p) {
      const int a = km.nearest(points.col(p));
      if (a != assign[static_cast<std::size_t>(p)]) {
        assign[static_cast<std::size_t>(p)] = a;
        changed = true;
      }
    }
    if (!changed) break;
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(points.rows(), k);
    Eigen::VectorXd count = Eigen::VectorXd::Zero(k);
    for (Eigen::Index p = 0; p < n; ++p) {
      sum.col(assign[static_cast<std::size_t>(p)]) += points.col(p);
      count(assign[static_cast<std::size_t>(p)]) += 1;
    }
    for (int j = 0; j < k; ++j) {
      if (count(j) > 0)
        km.centres_.col(j) = sum.col(j) / count(j);  // an empty cluster keeps its centre
    }
  }
  return km;
}

int KMeans::nearest(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  if (x.size() != centres_.rows()) {
    throw api::InputError("point", std::to_string(x.size()) + " dimensions",
                          "must have " + std::to_string(centres_.rows()));
  }
  if (!x.allFinite()) throw api::InputError("point", "non-finite", "all values finite");
  Eigen::Index best = 0;
  (centres_.colwise() - x).colwise().squaredNorm().minCoeff(&best);
  return static_cast<int>(best);
}

}  // namespace pbd::learning
