#include "pbd/perception/objects/motion.hpp"

#include <gtest/gtest.h>

#include "pbd/perception/error/error.hpp"
#include "pbd/perception/scene/evaluation.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::perception {
namespace {

struct Rendered {
  api::ObjectCatalog cat = api::load_object_catalog(api::default_object_catalog_path());
  sim::StereoRenderer renderer{sim::head_stereo_rig(280, 200), cat};
  sim::Scene scene;
  Rendered() {
    for (const auto& [name, x, y] : {std::tuple{"soda", -0.15, 0.05}, std::tuple{"cup", 0.1, 0.1},
                                     std::tuple{"bottle", 0.05, 0.25}}) {
      sim::PlacedObject o;
      o.model = cat.index_of(name);
      o.pose.translation() = Eigen::Vector3d(x, y, 0);
      scene.objects.push_back(o);
    }
  }
};

// Frames 0-4 still; 5-14 a hand reaches from (0, 0.4, 0.3) to over object
// `target`; 15-29 the object (when `carry`) moves 0.16 m along +x under the
// hand; 30-39 the hand goes back; from 40 on no hand and still.
// Also the true first and last frames whose labels differ from the previous frame's in >= 40
// pixels.
struct Sequence {
  std::vector<api::ImageRgb8> frames;
  int first_change = -1, last_change = -1;
};
Sequence sequence(const Rendered& r, std::size_t target, bool carry) {
  Sequence out;
  api::LabelImage previous = r.renderer.render(r.scene, 0).ids;
  const Eigen::Vector3d a = r.scene.objects[target].pose.translation();
  const Eigen::Vector3d b = a + Eigen::Vector3d(carry ? 0.16 : 0, 0, 0);
  const Eigen::Vector3d away(0, 0.4, 0.3), lift(0, 0, 0.16);
  for (int t = 0; t < 50; ++t) {
    sim::Scene s = r.scene;
    Eigen::Vector3d obj = a;
    if (t >= 15) obj = a + (b - a) * std::min(1.0, (t - 14) / 15.0);
    s.objects[target].pose.translation() = obj;
    if (t >= 5 && t < 40) {
      sim::Occluder h;
      if (t < 15)
        h.hand = away + (a + lift - away) * ((t - 4) / 10.0);
      else if (t < 30)
        h.hand = obj + lift;
      else
        h.hand = b + lift + (away - b - lift) * ((t - 29) / 10.0);
      h.elbow = h.hand + Eigen::Vector3d(0, 0.3, 0.15);
      s.occluder = h;
    }
    auto f = r.renderer.render(s, 100 + static_cast<std::uint64_t>(t));
    int changed = 0;
    for (std::size_t i = 0; i < f.ids.data.size(); ++i)
      changed += f.ids.data[i] != previous.data[i] ? 1 : 0;
    if (changed >= 40) {
      if (out.first_change < 0) out.first_change = t;
      out.last_change = t;
    }
    previous = f.ids;
    out.frames.push_back(std::move(f.left));
  }
  return out;
}

std::vector<api::ImageGray8> masks(const Rendered& r) {
  const auto f = r.renderer.render(r.scene, 99);
  std::vector<api::ImageGray8> m;
  for (std::size_t i = 0; i < r.scene.objects.size(); ++i)
    m.push_back(label_mask(f.ids, static_cast<std::uint16_t>(sim::kFirstObjectId + i)));
  return m;
}

TEST(MotionDetector, FindsTheMovedObjectAndTheStartAndEndOfItsMovement) {
  const Rendered r;
  const auto background = r.renderer.render(r.scene, 98).left;
  for (std::size_t target : {0U, 1U}) {
    MotionDetector d;
    d.set_background(background, masks(r));
    const auto seq = sequence(r, target, true);
    ASSERT_GT(seq.first_change, 4);
    for (const auto& f : seq.frames) d.add_frame(f);
    ASSERT_EQ(d.events().size(), 1U) << target;
    EXPECT_EQ(d.events()[0].object, target);
    EXPECT_NEAR(d.events()[0].start_frame, seq.first_change, 1);  // the hand comes into view
    EXPECT_NEAR(d.events()[0].end_frame, seq.last_change, 1);     // the hand leaves it
    EXPECT_FALSE(d.moving());
    EXPECT_EQ(d.moving_pixels(), 0U);
  }
}

TEST(MotionDetector, AHandThatMovesNothingGivesNoEvent) {
  const Rendered r;
  MotionDetector d;
  d.set_background(r.renderer.render(r.scene, 98).left, masks(r));
  bool saw_motion = false;
  for (const auto& f : sequence(r, 2, false).frames) {
    d.add_frame(f);
    saw_motion = saw_motion || d.moving();
  }
  EXPECT_TRUE(saw_motion);
  EXPECT_TRUE(d.events().empty());
}

TEST(MotionDetector, BadInputGivesTypedErrors) {
  auto code = [](auto&& f) {
    try {
      f();
    } catch (const PerceptionError& e) {
      return e.code();
    }
    return ErrorCode::kIo;
  };
  EXPECT_EQ(code([] { MotionDetector(MotionOptions{300, 40, 3, 0.5}); }), ErrorCode::kBadOption);
  EXPECT_EQ(code([] { MotionDetector(MotionOptions{25, 40, 3, 0.0}); }), ErrorCode::kBadOption);
  MotionDetector d;
  EXPECT_EQ(code([&] { d.add_frame(api::ImageRgb8(10, 10, 3)); }), ErrorCode::kBadOption);
  EXPECT_EQ(code([&] { d.set_background(api::ImageRgb8(10, 10, 1), {}); }), ErrorCode::kImageType);
  EXPECT_EQ(code([&] { d.set_background(api::ImageRgb8(10, 10, 3), {api::ImageGray8(9, 10, 1)}); }),
            ErrorCode::kImageSize);
  d.set_background(api::ImageRgb8(10, 10, 3), {api::ImageGray8(10, 10, 1)});
  EXPECT_EQ(code([&] { d.add_frame(api::ImageRgb8(11, 10, 3)); }), ErrorCode::kImageSize);
}

}  // namespace
}  // namespace pbd::perception
