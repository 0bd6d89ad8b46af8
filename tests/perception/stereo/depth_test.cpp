#include "pbd/perception/stereo/depth.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/core/utility.hpp>

#include "pbd/perception/error/error.hpp"
#include "pbd/perception/scene/cloud.hpp"
#include "pbd/perception/scene/evaluation.hpp"
#include "pbd/perception/scene/pcl_access.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::perception {
namespace {

struct Fixture {
  int w, h;
  api::StereoRig rig = sim::head_stereo_rig(w, h);
  api::ObjectCatalog cat = api::load_object_catalog(api::default_object_catalog_path());
  sim::StereoRenderer renderer{rig, cat};
  sim::StereoFrame frame(std::uint64_t seed) const {
    return renderer.render(sim::sample_scene(cat, seed), seed);
  }
};

DepthScore score(StereoDepth& sd, const Fixture& f, std::uint64_t first, int n) {
  DepthScore s;
  for (std::uint64_t seed = first; seed < first + static_cast<std::uint64_t>(n); ++seed) {
    const auto fr = f.frame(seed);
    s += score_depth(sd.compute(fr.left, fr.right), fr.depth, f.rig, 0.51, 1.01);
  }
  return s;
}

TEST(StereoDepth, SearchesOnlyTheValidRangeAndGatesDepth) {
  const Fixture f{280, 200};
  StereoDepth sd(f.rig);
  EXPECT_EQ(sd.num_disparities() % 16, 0);
  EXPECT_LE(sd.min_disparity(), f.rig.disparity_at(1.01));
  EXPECT_GE(sd.min_disparity() + sd.num_disparities() - 1, f.rig.disparity_at(0.51));
  EXPECT_LT(sd.num_disparities(), 48);  // OpenCV's default search would need 0..47
  const auto fr = f.frame(2);
  const DepthFrame d = sd.compute(fr.left, fr.right);
  std::size_t finite = 0, far = 0;
  for (std::size_t i = 0; i < d.depth.data.size(); ++i) {
    const float z = d.depth.data[i];
    if (std::isfinite(z)) {
      ++finite;
      EXPECT_GE(z, 0.51f);
      EXPECT_LE(z, 1.01f);
      EXPECT_NEAR(d.disparity.data[i], f.rig.disparity_at(z), 1e-3);
    } else if (std::isinf(z)) {
      ++far;
      EXPECT_TRUE(std::isnan(d.disparity.data[i]));
    }
  }
  EXPECT_EQ(finite, d.valid);
  EXPECT_GT(far, 0U);  // the far table and the floor are seen beyond the range
}

TEST(StereoDepth, IsAccurateOnRenderedScenesAndBeatsOpenCvsDefaults) {
  for (const auto& [w, h] : {std::pair{280, 200}, std::pair{640, 480}}) {
    const Fixture f{w, h};
    StereoDepth ours(f.rig);
    DepthOptions def;
    def.matcher = Matcher::kOpenCvDefault;
    StereoDepth baseline(f.rig, def);
    const DepthScore a = score(ours, f, 100, 4), b = score(baseline, f, 100, 4);
    EXPECT_GT(a.density(), 0.75) << w;
    EXPECT_LT(a.bad_rate(), 0.015) << w;
    EXPECT_LT(a.mean_abs_error_mm(), w == 280 ? 6.0 : 3.0) << w;
    EXPECT_GE(a.density(), b.density() - 0.005) << w;
    EXPECT_LE(a.bad_rate(), b.bad_rate()) << w;
    EXPECT_LE(a.mean_abs_error_mm(), b.mean_abs_error_mm()) << w;
  }
}

TEST(StereoDepth, LeftRightCheckAndSpeckleFilterRemoveBadMatches) {
  const Fixture f{280, 200};
  DepthOptions plain;
  plain.lr_max_diff_px = -1;
  plain.speckle_window_px = 0;
  plain.uniqueness_percent = 0;
  StereoDepth with(f.rig), without(f.rig, plain);
  const DepthScore a = score(with, f, 110, 3), b = score(without, f, 110, 3);
  EXPECT_LT(a.bad, b.bad);
  EXPECT_LT(a.spurious, b.spurious);
  EXPECT_LT(a.bad_rate(), b.bad_rate());
}

TEST(StereoDepth, OpenCvsSemiGlobalMatchingIsAnOption) {
  const Fixture f{280, 200};
  DepthOptions sgbm;
  sgbm.matcher = Matcher::kSemiGlobal;
  StereoDepth sd(f.rig, sgbm);
  const DepthScore s = score(sd, f, 120, 2);
  EXPECT_GT(s.density(), 0.75);
  EXPECT_LT(s.bad_rate(), 0.015);
}

TEST(StereoDepth, RangeSgmGivesTheSameDisparitiesOnAnyNumberOfThreads) {
  const Fixture f{280, 200};
  StereoDepth sd(f.rig);
  ASSERT_EQ(sd.options().matcher, Matcher::kRangeSgm);
  const auto fr = f.frame(5);
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const DepthFrame one = sd.compute(fr.left, fr.right);
  cv::setNumThreads(std::max(threads, 2));
  const DepthFrame two = sd.compute(fr.left, fr.right);
  cv::setNumThreads(threads);
  ASSERT_EQ(one.valid, two.valid);
  ASSERT_GT(one.valid, 10000U);
  for (std::size_t i = 0; i < one.disparity.data.size(); ++i) {
    const float a = one.disparity.data[i], b = two.disparity.data[i];
    ASSERT_TRUE(std::isnan(a) ? std::isnan(b) : a == b) << i;
  }
}

TEST(StereoDepth, BlockMatchingIsAnOption) {
  const Fixture f{280, 200};
  DepthOptions bm;
  bm.matcher = Matcher::kBlock;
  bm.block_size = 9;
  StereoDepth sd(f.rig, bm);
  const DepthScore s = score(sd, f, 120, 2);
  EXPECT_GT(s.density(), 0.5);
  EXPECT_LT(s.bad_rate(), 0.02);
}

TEST(StereoDepth, CloudIsOrganisedInTheTableFrameWithColour) {
  const Fixture f{280, 200};
  StereoDepth sd(f.rig);
  const auto fr = f.frame(3);
  const DepthFrame d = sd.compute(fr.left, fr.right);
  PointCloud c;
  depth_to_cloud(d.depth, fr.left, f.rig, c);
  EXPECT_EQ(c.width(), 280);
  EXPECT_EQ(c.height(), 200);
  EXPECT_EQ(c.valid_count(), d.valid);
  EXPECT_FALSE(c.far_points().empty());
  EXPECT_TRUE(c.sensor_origin().isApprox(f.rig.table_from_left.translation()));
  const auto& pcl_cloud = CloudAccess::pcl(c);
  EXPECT_TRUE(pcl_cloud.isOrganized());
  EXPECT_FALSE(pcl_cloud.is_dense);
  int table_px = 0, near_plane = 0;
  for (int v = 0; v < 200; ++v) {
    for (int u = 0; u < 280; ++u) {
      if (!c.valid(u, v)) continue;
      EXPECT_EQ(c.colour(u, v)[0], fr.left.at(u, v, 0));
      if (fr.ids.at(u, v) == sim::kTableId) {
        ++table_px;
        near_plane += std::abs(c.point(u, v).z()) < 0.01 ? 1 : 0;  // the table top is z = 0
      }
    }
  }
  ASSERT_GT(table_px, 10000);
  EXPECT_GT(near_plane, table_px * 97 / 100);
}

TEST(StereoDepth, RejectsBadInputNamingTheProblem) {
  const Fixture f{280, 200};
  StereoDepth sd(f.rig);
  const auto fr = f.frame(4);
  const auto code_of = [&](const api::Image<std::uint8_t>& l, const api::Image<std::uint8_t>& r) {
    try {
      (void)sd.compute(l, r);
    } catch (const PerceptionError& e) {
      return e.code();
    }
    return ErrorCode::kIo;  // (no error)
  };
  EXPECT_EQ(code_of(fr.left, api::Image<std::uint8_t>(200, 100, 3)), ErrorCode::kImageSize);
  EXPECT_EQ(code_of(api::Image<std::uint8_t>(200, 100, 3), api::Image<std::uint8_t>(200, 100, 3)),
            ErrorCode::kImageSize);
  EXPECT_EQ(code_of(fr.left, api::Image<std::uint8_t>(280, 200, 1)), ErrorCode::kImageType);
  EXPECT_EQ(code_of(api::Image<std::uint8_t>(280, 200, 4), api::Image<std::uint8_t>(280, 200, 4)),
            ErrorCode::kImageType);
  EXPECT_EQ(code_of(api::Image<std::uint8_t>(), api::Image<std::uint8_t>()), ErrorCode::kImageType);
  // A blank pair has nothing to match.
  const api::Image<std::uint8_t> grey(280, 200, 3, 128);
  EXPECT_EQ(code_of(grey, grey), ErrorCode::kNoValidDisparity);

  api::StereoRig skew = f.rig;
  skew.left_from_right.linear() =
      Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).toRotationMatrix();
  try {
    StereoDepth bad(skew);
    FAIL();
  } catch (const PerceptionError& e) {
    EXPECT_EQ(e.code(), ErrorCode::kCalibrationInconsistent);
    EXPECT_EQ(e.field(), "rig.left_from_right");
  }
  DepthOptions o;
  o.block_size = 4;
  EXPECT_THROW(StereoDepth(f.rig, o), PerceptionError);
  PointCloud c;
  api::DepthImage nan_depth(280, 200, 1, std::numeric_limits<float>::quiet_NaN());
  try {
    depth_to_cloud(nan_depth, fr.left, f.rig, c);
    FAIL();
  } catch (const PerceptionError& e) {
    EXPECT_EQ(e.code(), ErrorCode::kEmptyCloud);
  }
}

}  // namespace
}  // namespace pbd::perception
