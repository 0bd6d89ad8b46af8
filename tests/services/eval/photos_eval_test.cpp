// pbd-eval photos on the real colour photographs of Debian's opencv-doc:
// the annotations agree with each pair's published ground truth, and CCH
// recognition and localisation work on real photographs (figures in
// docs/evaluation.md; this only guards against regressions).
#include <gtest/gtest.h>

#include <fstream>

#include "pbd/api/error.hpp"
#include "photos_eval.hpp"

namespace pbd {
namespace {

TEST(PhotoEvaluation, LocalisesHandMarkedObjectsInRealPhotographs) {
  eval::PhotoEvalOptions o;
  o.images_dir = PBD_OPENCV_SAMPLES_DIR;
  const auto rs = eval::evaluate_photos(o);
  ASSERT_GE(rs.size(), 8U);
  int right = 0, near = 0, box_near = 0;
  for (const auto& r : rs) {
    // The truth maps each box onto the same pixels in the scene photograph:
    // much closer than a quarter-box shift of it (a wrong box, a box on
    // something off the homography's plane or a wrong disparity scale fails).
    EXPECT_LT(r.truth_residual, 0.5 * r.shifted_residual) << r.pair << " " << r.object;
    right += r.recognised == r.object ? 1 : 0;
    near += r.error_px <= 0.25 * r.box_px ? 1 : 0;
    box_near += r.box_window_error_px <= 0.25 * r.box_px ? 1 : 0;
  }
  EXPECT_GE(right, static_cast<int>(rs.size()) - 1);
  // Search windows of several sizes: 7 of 8 within a quarter of the box
  // diagonal with each palette of 10-16 colours (4 of 8 with the box's
  // window alone); at least 3 in 4 leaves one object of margin.
  EXPECT_GE(4 * near, 3 * static_cast<int>(rs.size()));
  EXPECT_GT(near, box_near);
}

TEST(PhotoEvaluation, BadAnnotationsAreTypedErrors) {
  eval::PhotoEvalOptions o;
  o.images_dir = PBD_OPENCV_SAMPLES_DIR;
  o.annotations = "/nonexistent/annotations.json";
  EXPECT_THROW((void)eval::evaluate_photos(o), api::InputError);
  const std::string path = testing::TempDir() + "/bad_photos.json";
  std::ofstream(path)
      << R"({"pairs": [{"name": "g", "model_image": "graf1.png", "scene_image": "graf3.png",
    "truth": {"homography_file": "H1to3p.xml"}, "objects": [{"name": "off", "box": [700, 600, 900, 700]}]}]})";
  o.annotations = path;
  EXPECT_THROW((void)eval::evaluate_photos(o), api::InputError);
}

}  // namespace
}  // namespace pbd
