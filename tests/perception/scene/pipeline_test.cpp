#include "pbd/perception/scene/pipeline.hpp"

#include <gtest/gtest.h>

#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::perception {
namespace {

TEST(StereoPipeline, CountsBadFramesByKindAndKeepsGoing) {
  const auto rig = sim::head_stereo_rig(280, 200);
  const auto cat = api::load_object_catalog(api::default_object_catalog_path());
  const sim::StereoRenderer renderer(rig, cat);
  StereoPipeline p(rig);
  const sim::Scene scene = sim::sample_scene(cat, 300);
  const auto good = renderer.render(scene, 1);

  auto r = p.process(good.left, good.right);
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r.value().scene.objects.empty());
  const std::size_t occupied = p.map().occupied_count();
  EXPECT_GT(occupied, 1000U);

  const auto small = p.process(good.left, api::Image<std::uint8_t>(100, 80, 3));
  ASSERT_FALSE(small.has_value());
  EXPECT_EQ(small.error().code, ErrorCode::kImageSize);
  EXPECT_EQ(small.error().field, "right");
  EXPECT_NE(small.error().message.find("100x80"), std::string::npos);

  const api::Image<std::uint8_t> blank(280, 200, 3, 90);
  const auto none = p.process(blank, blank);
  ASSERT_FALSE(none.has_value());
  EXPECT_EQ(none.error().code, ErrorCode::kNoValidDisparity);
  EXPECT_EQ(p.map().occupied_count(), occupied);  // a bad frame leaves the map alone

  const auto again = p.process(good.left, good.right);
  EXPECT_TRUE(again.has_value());
  EXPECT_EQ(p.frames_ok(), 2U);
  EXPECT_EQ(p.frames_failed(), 2U);
  EXPECT_EQ(p.errors()[static_cast<std::size_t>(ErrorCode::kImageSize)], 1U);
  EXPECT_EQ(p.errors()[static_cast<std::size_t>(ErrorCode::kNoValidDisparity)], 1U);
}

}  // namespace
}  // namespace pbd::perception
