// Assembly simulator: seeded, noise as stated, closed convex models, truth in time order.

#include <gtest/gtest.h>

#include <cmath>

#include "pbd/learning/behaviour/polyhedron.hpp"
#include "pbd/sim/devices/assembly.hpp"

using namespace pbd;

namespace {
constexpr sim::AssemblyTask kTasks[] = {sim::AssemblyTask::kPegInHole,
                                        sim::AssemblyTask::kBoxOnTable,
                                        sim::AssemblyTask::kBlockIntoCorner};
}

TEST(AssemblySim, SeededAndDifferentAcrossSeeds) {
  for (const auto task : kTasks) {
    const auto a = sim::record_assembly(task, {1e-4, 1e-3}, 4);
    const auto b = sim::record_assembly(task, {1e-4, 1e-3}, 4);
    const auto c = sim::record_assembly(task, {1e-4, 1e-3}, 5);
    ASSERT_EQ(a.stamps_s.size(), b.stamps_s.size());
    EXPECT_TRUE(a.moved.poses.back().isApprox(b.moved.poses.back()));
    EXPECT_FALSE(a.moved.true_poses.front().isApprox(c.moved.true_poses.front()));
  }
}

TEST(AssemblySim, ModelsAreClosedConvexAndTruthIsOrdered) {
  for (const auto task : kTasks) {
    const auto r = sim::record_assembly(task, {}, 1);
    EXPECT_NO_THROW(
        (void)learning::Polyhedron::make(r.moved.id, r.moved.shape.vertices, r.moved.shape.faces));
    for (const auto& e : r.environment) {
      EXPECT_NO_THROW((void)learning::Polyhedron::make(e.id, e.shape.vertices, e.shape.faces));
      EXPECT_EQ(e.poses.size(), r.stamps_s.size());
    }
    EXPECT_EQ(r.moved.poses.size(), r.stamps_s.size());
    for (std::size_t i = 1; i < r.stamps_s.size(); ++i) ASSERT_GT(r.stamps_s[i], r.stamps_s[i - 1]);
    ASSERT_FALSE(r.truth.empty());
    for (std::size_t i = 0; i < r.truth.size(); ++i) {
      EXPECT_LT(r.truth[i].start_s, r.truth[i].stop_s);
      if (i > 0) {
        EXPECT_LE(r.truth[i - 1].stop_s, r.truth[i].start_s);
      }
      EXPECT_NEAR(r.truth[i].direction.norm(), 1.0, 1e-12);
    }
  }
}

TEST(AssemblySim, NoiseHasTheStatedSpread) {
  const double sigma = 1e-3;
  const auto r = sim::record_assembly(sim::AssemblyTask::kBlockIntoCorner, {sigma, 0}, 9);
  double sum2 = 0;
  int n = 0;
  for (std::size_t i = 0; i < r.stamps_s.size(); ++i) {
    const Eigen::Vector3d d = r.moved.poses[i].translation() - r.moved.true_poses[i].translation();
    sum2 += d.squaredNorm();
    n += 3;
    EXPECT_TRUE(r.moved.poses[i].linear().isApprox(r.moved.true_poses[i].linear()));
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), sigma, 0.1 * sigma);
  EXPECT_THROW((void)sim::record_assembly(sim::AssemblyTask::kPegInHole, {-1, 0}, 1),
               std::invalid_argument);
}
