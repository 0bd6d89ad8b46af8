#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace pbd::learning {

/// K-means clusters in D dimensions (Lloyd's algorithm, k-means++ seeding).
class KMeans {
 public:
  /// Clusters the columns of `points` (D x P) into `k` clusters; seeded, so
  /// the same data and seed give the same clusters. Throws api::InputError
  /// for k < 1, fewer points than k, or non-finite values.
  static KMeans fit(const Eigen::MatrixXd& points, int k, std::uint64_t seed,
                    int max_iterations = 100);
  /// Clusters from given centres (D x K), e.g. loaded from a file.
  explicit KMeans(Eigen::MatrixXd centres);

  /// Index of the nearest centre to `x` (D-vector). Throws api::InputError
  /// for a wrong size or a non-finite value.
  [[nodiscard]] int nearest(const Eigen::Ref<const Eigen::VectorXd>& x) const;
  [[nodiscard]] int k() const noexcept { return static_cast<int>(centres_.cols()); }
  [[nodiscard]] int dims() const noexcept { return static_cast<int>(centres_.rows()); }
  /// D x K centres.
  [[nodiscard]] const Eigen::MatrixXd& centres() const noexcept { return centres_; }

 private:
  Eigen::MatrixXd centres_;
};

}  // namespace pbd::learning
