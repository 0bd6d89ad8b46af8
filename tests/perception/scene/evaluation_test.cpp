#include "pbd/perception/scene/evaluation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pbd/perception/error/error.hpp"

namespace pbd::perception {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

TEST(Evaluation, ScoresDepthAgainstTheTruth) {
  api::PinholeCamera cam{4, 1, 100, 100, 1.5, 0};
  const auto rig =
      api::StereoRig::rectified(cam, 0.1, Eigen::Isometry3d::Identity());  // f b = 10 px m
  api::DepthImage truth(4, 1, 1);
  truth.data = {0.8f, 0.8f, 0.8f, 2.0f};  // the last pixel is out of range
  DepthFrame est;
  est.depth = api::DepthImage(4, 1, 1);
  est.disparity = api::DisparityImage(4, 1, 1);
  // 12.5 px true disparity: one exact, one 3 px off (bad), one missing; a spurious estimate out of
  // range.
  est.depth.data = {0.8f, 10.0f / 15.5f, kNaN, 0.9f};
  est.disparity.data = {12.5f, 15.5f, kNaN, 10.0f / 0.9f};
  const DepthScore s = score_depth(est, truth, rig, 0.5, 1.0);
  EXPECT_EQ(s.truth_pixels, 3U);
  EXPECT_EQ(s.estimated, 2U);
  EXPECT_EQ(s.bad, 1U);
  EXPECT_EQ(s.spurious, 1U);
  EXPECT_NEAR(s.density(), 2.0 / 3, 1e-12);
  EXPECT_NEAR(s.bad_rate(), 0.5, 1e-12);
  EXPECT_NEAR(s.bad_rate_all(), 2.0 / 3, 1e-12);
  EXPECT_NEAR(s.mean_abs_error_mm(), 1000 * (0.8 - 10.0 / 15.5) / 2, 1e-3);
  DepthScore sum = s;
  sum += s;
  EXPECT_EQ(sum.truth_pixels, 6U);
  EXPECT_NEAR(sum.bad_rate(), 0.5, 1e-12);
  EXPECT_THROW((void)score_depth(est, api::DepthImage(3, 1, 1), rig, 0.5, 1.0), PerceptionError);
}

TEST(Evaluation, MaskIouAndLabelMasks) {
  api::LabelImage labels(4, 2, 1);
  labels.data = {1, 1, 2, 0, 1, 2, 2, 0};
  const auto a = label_mask(labels, 1), b = label_mask(labels, 2);
  EXPECT_EQ(a.data, (std::vector<std::uint8_t>{255, 255, 0, 0, 255, 0, 0, 0}));
  EXPECT_DOUBLE_EQ(mask_iou(a, a), 1.0);
  EXPECT_DOUBLE_EQ(mask_iou(a, b), 0.0);
  api::ImageGray8 c = a;
  c.data[2] = 255;  // one more pixel
  EXPECT_DOUBLE_EQ(mask_iou(a, c), 3.0 / 4.0);
  EXPECT_DOUBLE_EQ(mask_iou(api::ImageGray8(4, 2, 1, 0), api::ImageGray8(4, 2, 1, 0)), 0.0);
}

TEST(Evaluation, ComparesVoxelSetsExactlyAndWithinAVoxel) {
  const std::vector<Eigen::Vector3i> truth{{0, 0, 0}, {1, 0, 0}, {5, 5, 5}};
  const std::vector<Eigen::Vector3i> est{{0, 0, 0}, {2, 0, 0}, {9, 9, 9}, {0, 0, 0}};
  const auto exact = compare_voxels(est, truth, 0);
  EXPECT_EQ(exact.estimated, 3U);  // duplicates count once
  EXPECT_EQ(exact.truth, 3U);
  EXPECT_EQ(exact.matched, 1U);
  EXPECT_EQ(exact.recalled, 1U);
  const auto near = compare_voxels(est, truth, 1);
  EXPECT_EQ(near.matched, 2U);   // (2,0,0) touches (1,0,0)
  EXPECT_EQ(near.recalled, 2U);  // (5,5,5) has no estimate near it
  EXPECT_NEAR(near.precision(), 2.0 / 3, 1e-12);
}

}  // namespace
}  // namespace pbd::perception
