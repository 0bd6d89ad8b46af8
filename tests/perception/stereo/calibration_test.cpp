#include "pbd/perception/stereo/calibration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "pbd/perception/error/error.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::perception {
namespace {

using Pairs = std::vector<std::pair<api::Image<std::uint8_t>, api::Image<std::uint8_t>>>;

// A raw (unrectified) pair: the right camera is turned by about a degree and
// has a 2 % longer focal length and a shifted principal point.
api::StereoRig raw_rig() {
  api::StereoRig rig = sim::head_stereo_rig(640, 480);
  rig.right.fx *= 1.02;
  rig.right.fy *= 1.02;
  rig.right.cx += 6;
  rig.right.cy -= 4;
  rig.left_from_right.linear() = (Eigen::AngleAxisd(0.015, Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(-0.008, Eigen::Vector3d::UnitX()))
                                     .toRotationMatrix();
  return rig;
}

Pairs rendered_pairs(const api::StereoRig& rig, int count) {
  sim::RenderOptions opt;
  opt.supersample = 3;
  const sim::StereoRenderer r(rig, api::load_object_catalog(api::default_object_catalog_path()),
                              opt);
  Pairs pairs;
  std::uint64_t seed = 0;
  for (const auto& board : sim::sample_chessboard_poses(rig, count, 3)) {
    sim::Scene s;
    s.table_visible = false;
    s.chessboard = board;
    const auto f = r.render(s, ++seed);
    pairs.emplace_back(f.left, f.right);
  }
  return pairs;
}

// Mean |v_left - v_right| of rectified chessboard corners over all pairs where both are found.
double row_disagreement(const Rectifier& rect, const Pairs& pairs, const ChessboardSpec& board,
                        int* pairs_found = nullptr) {
  double sum = 0;
  int n = 0, found = 0;
  for (const auto& [l, r] : pairs) {
    const auto cl = find_chessboard(l, board), cr = find_chessboard(r, board);
    if (!cl || !cr) continue;
    ++found;
    for (std::size_t i = 0; i < cl->size(); ++i) {
      const Eigen::Vector2d a = rect.rectify_left_point((*cl)[i].cast<double>());
      const Eigen::Vector2d b = rect.rectify_right_point((*cr)[i].cast<double>());
      sum += std::abs(a.y() - b.y());
      ++n;
    }
  }
  if (pairs_found != nullptr) *pairs_found = found;
  return n ? sum / n : 1e9;
}

TEST(Calibration, RecoversTheRenderedRigAndRectifiesItsRows) {
  const api::StereoRig rig = raw_rig();
  const Pairs pairs = rendered_pairs(rig, 12);
  ASSERT_EQ(pairs.size(), 12U);
  const ChessboardSpec board;  // 9x6, 25 mm: the renderer's default board
  const StereoCalibration c = calibrate_stereo(pairs, board);
  EXPECT_EQ(c.pairs_used, 12);
  EXPECT_LT(c.rms_px, 0.3);
  EXPECT_NEAR(c.K1(0, 0), rig.left.fx, 0.01 * rig.left.fx);
  EXPECT_NEAR(c.K2(0, 0), rig.right.fx, 0.01 * rig.right.fx);
  EXPECT_NEAR(c.K2(0, 2), rig.right.cx, 3.0);
  // X_r = R X_l + T: the right camera is +baseline along x, so T is about (-b, 0, 0).
  EXPECT_NEAR(c.T.norm(), rig.baseline_m(), 0.01 * rig.baseline_m());
  const Eigen::Matrix3d r_true = rig.left_from_right.linear().transpose();
  EXPECT_LT(Eigen::AngleAxisd(c.R * r_true.transpose()).angle(), 0.002);
  const auto rect_rig = c.rectified_rig();
  EXPECT_NEAR(rect_rig.baseline_m(), rig.baseline_m(), 0.01 * rig.baseline_m());

  const Rectifier rect(c);
  // Held-out views: corners of the same board point land on the same row after rectification.
  const Pairs held_out = rendered_pairs(rig, 4);
  int found = 0;
  EXPECT_LT(row_disagreement(rect, held_out, board, &found), 0.25);
  EXPECT_EQ(found, 4);
  // And so they do in the rectified images themselves.
  api::Image<std::uint8_t> rl, rr;
  rect.rectify(held_out[0].first, held_out[0].second, rl, rr);
  const auto cl = find_chessboard(rl, board), cr = find_chessboard(rr, board);
  ASSERT_TRUE(cl && cr);
  double dy = 0;
  for (std::size_t i = 0; i < cl->size(); ++i) dy += std::abs((*cl)[i].y() - (*cr)[i].y());
  EXPECT_LT(dy / static_cast<double>(cl->size()), 0.4);
}

TEST(Calibration, WorksOnRealPhotographsOfAChessboard) {
  // Debian's opencv-doc ships OpenCV's stereo set: left01..14 / right01..14 (no 10), 9x6 inner
  // corners.
  const std::string dir = PBD_OPENCV_SAMPLES_DIR;
  ASSERT_TRUE(std::filesystem::exists(dir + "/left01.jpg"))
      << "install opencv-doc (deploy/debian-packages.txt)";
  Pairs pairs;
  for (int i = 1; i <= 14; ++i) {
    char l[32], r[32];
    std::snprintf(l, sizeof l, "/left%02d.jpg", i);
    std::snprintf(r, sizeof r, "/right%02d.jpg", i);
    if (!std::filesystem::exists(dir + l)) continue;
    pairs.emplace_back(read_image(dir + l, true), read_image(dir + r, true));
  }
  ASSERT_GE(pairs.size(), 13U);
  EXPECT_EQ(pairs[0].first.width, 640);
  EXPECT_EQ(pairs[0].first.channels, 1);
  const ChessboardSpec board{9, 6, 0.025};
  const StereoCalibration c = calibrate_stereo(pairs, board);
  EXPECT_GE(c.pairs_used, 10);
  EXPECT_LT(c.rms_px, 1.0);
  // The two cameras are side by side (the baseline is mostly along x).
  EXPECT_GT(std::abs(c.T.x()), 3 * std::abs(c.T.y()));
  EXPECT_GT(std::abs(c.T.x()), 3 * std::abs(c.T.z()));
  const Rectifier rect(c);
  EXPECT_LT(row_disagreement(rect, pairs, board), 0.6);

  const std::string path = testing::TempDir() + "/opencv_stereo.yml";
  save_calibration(c, path);
  const StereoCalibration back = load_calibration(path);
  EXPECT_TRUE(back.K1.isApprox(c.K1));
  EXPECT_TRUE(back.P2.isApprox(c.P2));
  EXPECT_EQ(back.width, 640);
  EXPECT_NEAR(back.rms_px, c.rms_px, 1e-9);
}

TEST(Calibration, FileStorageRoundTripAndBadFiles) {
  const StereoCalibration c = calibrate_stereo(rendered_pairs(raw_rig(), 6), ChessboardSpec{});
  for (const char* ext : {".yml", ".xml"}) {
    const std::string path = testing::TempDir() + "/calib" + ext;
    save_calibration(c, path);
    const StereoCalibration b = load_calibration(path);
    EXPECT_TRUE(b.R.isApprox(c.R, 1e-12));
    EXPECT_TRUE(b.T.isApprox(c.T, 1e-12));
    EXPECT_TRUE(b.D2.isApprox(c.D2, 1e-12));
    EXPECT_TRUE(b.Q.isApprox(c.Q, 1e-12));
  }
  const auto code_of = [](const std::string& path) {
    try {
      (void)load_calibration(path);
    } catch (const PerceptionError& e) {
      return std::pair{e.code(), e.field()};
    }
    return std::pair{ErrorCode::kIo, std::string("(no error)")};
  };
  EXPECT_EQ(code_of("/nonexistent/calib.yml").first, ErrorCode::kCalibrationMissing);
  const std::string dir = testing::TempDir();
  {
    std::ofstream f(dir + "/nokey.yml");
    f << "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n";
  }
  EXPECT_EQ(code_of(dir + "/nokey.yml"),
            std::pair(ErrorCode::kCalibrationMissing, std::string("K1")));
  {
    std::ofstream f(dir + "/badk.yml");
    f << "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
         "K1: !!opencv-matrix\n   rows: 2\n   cols: 2\n   dt: d\n   data: [ 1., 0., 0., 1. ]\n";
  }
  EXPECT_EQ(code_of(dir + "/badk.yml"),
            std::pair(ErrorCode::kCalibrationInconsistent, std::string("K1")));
  {
    std::ofstream f(dir + "/badsize.yml");
    f << "%YAML:1.0\n---\nimage_width: 0\nimage_height: 480\n";
  }
  EXPECT_EQ(code_of(dir + "/badsize.yml").first, ErrorCode::kCalibrationInconsistent);
  StereoCalibration bad = c;
  bad.P2(1, 2) += 5;  // rows no longer shared
  save_calibration(bad, dir + "/badp2.yml");
  EXPECT_EQ(code_of(dir + "/badp2.yml"),
            std::pair(ErrorCode::kCalibrationInconsistent, std::string("P2")));
}

TEST(Calibration, RejectsBadInputNamingTheProblem) {
  Pairs pairs = rendered_pairs(raw_rig(), 3);
  pairs[1].second = api::Image<std::uint8_t>(320, 240, 3);
  try {
    (void)calibrate_stereo(pairs, ChessboardSpec{});
    FAIL();
  } catch (const PerceptionError& e) {
    EXPECT_EQ(e.code(), ErrorCode::kImageSize);
    EXPECT_EQ(e.field(), "pairs[1].right");
  }
  pairs[1].second = api::Image<std::uint8_t>(640, 480, 3, 128);  // no board in it
  try {
    (void)calibrate_stereo(pairs, ChessboardSpec{});
    FAIL();
  } catch (const PerceptionError& e) {
    EXPECT_EQ(e.code(), ErrorCode::kBadOption);
    EXPECT_EQ(e.field(), "pairs");
  }
  EXPECT_THROW((void)find_chessboard(api::Image<std::uint8_t>(10, 10, 2), ChessboardSpec{}),
               PerceptionError);
  EXPECT_FALSE(
      find_chessboard(api::Image<std::uint8_t>(64, 48, 1, 200), ChessboardSpec{}).has_value());
  EXPECT_THROW((void)read_image("/nonexistent.png"), PerceptionError);
}

}  // namespace
}  // namespace pbd::perception
