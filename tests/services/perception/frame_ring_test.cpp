// pbd-perception's frame ring (services/perception/frame_ring.hpp): lookup of
// the frame just before a time, eviction by count and by age.

#include "frame_ring.hpp"

#include <gtest/gtest.h>

#include "pbd/api/error.hpp"

namespace pbd::perception_service {
namespace {

std::vector<std::uint8_t> bytes(int w, int h, std::uint8_t v) {
  return std::vector<std::uint8_t>(static_cast<std::size_t>(w * h * 3), v);
}

TEST(FrameRing, FindsTheFrameJustBeforeATime) {
  FrameRing ring(4, 3, 8);
  EXPECT_EQ(ring.bytes(), 8U * 2 * 4 * 3 * 3);
  std::size_t i = 0;
  EXPECT_EQ(ring.find(1.0, i), FrameRing::Lookup::kNone);
  for (int k = 0; k < 5; ++k) {
    const auto l = bytes(4, 3, static_cast<std::uint8_t>(k)),
               r = bytes(4, 3, static_cast<std::uint8_t>(100 + k));
    ring.push(0.1 * k, static_cast<std::uint64_t>(k), l.data(), r.data());
  }
  ASSERT_EQ(ring.find(0.25, i), FrameRing::Lookup::kFound);
  EXPECT_EQ(ring.seq(i), 2U);
  api::ImageRgb8 left, right;
  ring.copy(i, left, right);
  EXPECT_EQ(left.width, 4);
  EXPECT_EQ(left.data[5], 2);
  EXPECT_EQ(right.data[0], 102);
  // After the newest frame: it is the best so far, but a later one may come.
  ASSERT_EQ(ring.find(0.55, i), FrameRing::Lookup::kNotYet);
  EXPECT_EQ(ring.seq(i), 4U);
  // Before every frame, none evicted.
  EXPECT_EQ(ring.find(-1.0, i), FrameRing::Lookup::kNone);
}

TEST(FrameRing, EvictsTheOldestWhenFullButNotForItsAge) {
  FrameRing ring(2, 2, 3);
  const auto l = bytes(2, 2, 1);
  for (int k = 0; k < 5; ++k) ring.push(0.1 * k, static_cast<std::uint64_t>(k), l.data(), l.data());
  EXPECT_EQ(ring.size(), 3U);
  EXPECT_EQ(ring.evicted(), 2U);
  std::size_t i = 0;
  EXPECT_EQ(ring.find(0.15, i), FrameRing::Lookup::kEvicted);
  ASSERT_EQ(ring.find(0.25, i), FrameRing::Lookup::kFound);
  EXPECT_EQ(ring.seq(i), 2U);
  // Far ahead in device time (a fast playback): the older frames stay until
  // their slots are needed.
  ring.push(500.0, 5, l.data(), l.data());
  EXPECT_EQ(ring.size(), 3U);
  ASSERT_EQ(ring.find(0.45, i), FrameRing::Lookup::kFound);
  EXPECT_EQ(ring.seq(i), 4U);
  ASSERT_EQ(ring.find(0.35, i), FrameRing::Lookup::kFound);
  EXPECT_EQ(ring.seq(i), 3U);
  EXPECT_EQ(ring.find(0.25, i), FrameRing::Lookup::kEvicted);  // the slot frame 5 took
  EXPECT_THROW(FrameRing(0, 2, 3), api::InputError);
  EXPECT_THROW(FrameRing(2, 2, 0), api::InputError);
}

}  // namespace
}  // namespace pbd::perception_service
