#pragma once

// Test support: small synthetic demonstration bundles (bundle/bundle.hpp) with
// random streams and noise images, for the bundle and pbd-devices tests.
// Header-only so that only the tests that use it link pbd::sim::stereo and pbd::sim::devices.

#include <filesystem>
#include <random>
#include <string>

#include "pbd/bundle/bundle.hpp"
#include "pbd/sim/devices/task_script.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::test {

/// Streams of random values: `glove_per_hand` glove samples per hand at
/// 30 Hz (the right hand 1 ms after the left) and `tracker_per_hand` tracker
/// samples per hand at 15 Hz (stamps i / 15 s), drawn from `seed`.
inline bundle::BundleStreams sample_streams(int glove_per_hand, int tracker_per_hand,
                                            std::uint64_t seed) {
  bundle::BundleStreams s;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n;
  s.tracker.emplace();
  for (std::size_t h = 0; h < 2; ++h) {
    for (int i = 0; i < glove_per_hand; ++i) {
      api::GloveSample g;
      g.stamp_s = i / 30.0 + 0.001 * static_cast<double>(h);
      for (int j = 0; j < api::kGloveJoints; ++j) g.joints[j] = n(rng);
      g.position = {n(rng), n(rng), n(rng)};
      g.euler = {n(rng), n(rng), n(rng)};
      s.glove[h].push_back(g);
    }
    for (int i = 0; i < tracker_per_hand; ++i) {
      api::TrackerSample t;
      t.stamp_s = i / 15.0;
      t.reference_position = {n(rng), n(rng), n(rng)};
      t.reference_euler = {n(rng), n(rng), n(rng)};
      for (auto& tip : t.tips) tip = {n(rng), n(rng), n(rng)};
      (*s.tracker)[h].push_back(t);
    }
  }
  return s;
}

/// Manifest fields of a sample bundle of `width` x `height` pairs at 3 fps
/// (glove 30 Hz, tracker 15 Hz, the head rig, sim::world_to_table()).
inline bundle::BundleInfo sample_info(const std::string& name, int width, int height) {
  bundle::BundleInfo info;
  info.name = name;
  info.task = "test";
  info.devices.glove_rate_hz = 30;
  info.devices.tracker_rate_hz = 15;
  info.devices.stereo_fps = 3;
  info.devices.image_width = width;
  info.devices.image_height = height;
  info.calibration = sim::head_stereo_rig(width, height);
  info.world_to_table = sim::world_to_table();
  return info;
}

/// An RGB image of random bytes drawn from `seed`.
inline api::ImageRgb8 noise_image(int width, int height, std::uint64_t seed) {
  api::ImageRgb8 img(width, height, 3);
  std::mt19937_64 rng(seed);
  for (auto& v : img.data) v = static_cast<std::uint8_t>(rng());
  return img;
}

/// Writes a sample bundle at `dir`: `frames` pairs at i / 3 s (left image
/// noise_image(seed 2i), right 2i + 1) and sample_streams(glove_per_hand,
/// tracker_per_hand, 7).
inline void write_sample_bundle(const std::filesystem::path& dir, int frames, int width, int height,
                                int glove_per_hand, int tracker_per_hand) {
  bundle::BundleWriter w(dir, sample_info(dir.filename().string(), width, height));
  for (int i = 0; i < frames; ++i) {
    w.add_frame(i / 3.0, noise_image(width, height, 2 * static_cast<std::uint64_t>(i)),
                noise_image(width, height, 2 * static_cast<std::uint64_t>(i) + 1));
  }
  w.finish(sample_streams(glove_per_hand, tracker_per_hand, 7));
}

}  // namespace pbd::test
