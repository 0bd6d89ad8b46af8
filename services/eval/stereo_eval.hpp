#pragma once

// pbd-eval stereo and pbd-eval calibration (stereo_eval.cpp).

#include <cstdint>
#include <string>

namespace pbd::eval {

struct StereoEvalOptions {
  std::uint64_t first_seed = 1000;  ///< held-out scenes: seeds no test or tuning uses
  int scenes = 20;
  int width = 280;
  int height = 200;
  std::string matcher = "range-sgm";  ///< range-sgm (the pipeline's default), sgbm (OpenCV's
                                      ///< 3-way), bm, opencv-default
  std::string table = "ransac";       ///< ransac, known
  double resolution_m = 0.01;
  bool occluder = true;  ///< let the sampler put a hand and arm over some scenes
};

/// Prints depth, segmentation and octomap figures on held-out rendered scenes; returns the exit
/// code.
int eval_stereo(const StereoEvalOptions& o);

/// Calibrates from left*.jpg/right*.jpg pairs in `dir` (9x6 board) and prints the figures; writes
/// `out` if set.
int eval_calibration(const std::string& dir, const std::string& out);

}  // namespace pbd::eval
