#include "pbd/perception/objects/colour_histograms.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numeric>

#include "pbd/perception/error/error.hpp"
#include "pbd/perception/objects/pictures.hpp"
#include "pbd/perception/scene/evaluation.hpp"
#include "pbd/perception/stereo/calibration.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::perception {
namespace {

api::ImageRgb8 solid(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  api::ImageRgb8 im(w, h, 3);
  for (std::size_t i = 0; i < im.pixels(); ++i)
    im.data[3 * i] = r, im.data[3 * i + 1] = g, im.data[3 * i + 2] = b;
  return im;
}

template <class F>
ErrorCode code_of(F&& f) {
  try {
    f();
  } catch (const PerceptionError& e) {
    return e.code();
  }
  return ErrorCode::kIo;  // (no error)
}

TEST(HueHistogram, PutsPureHuesInTheirBinsAndIsNormalised) {
  const api::ImageGray8 mask(20, 10, 1, 255);
  // (R, G, B) -> hue: red 0, yellow 60, green 120, cyan 180, blue 240, magenta 300 degrees; 30
  // degrees a bin.
  const std::array<std::array<std::uint8_t, 3>, 6> colours{
      {{255, 0, 0}, {255, 255, 0}, {0, 255, 0}, {0, 255, 255}, {0, 0, 255}, {255, 0, 255}}};
  for (std::size_t k = 0; k < colours.size(); ++k) {
    const auto h = hue_histogram(solid(20, 10, colours[k][0], colours[k][1], colours[k][2]), mask);
    EXPECT_DOUBLE_EQ(h[2 * k], 1.0) << k;
    EXPECT_NEAR(std::accumulate(h.begin(), h.end(), 0.0), 1.0, 1e-12);
  }
  // Half orange (hue 30), half grey: the grey half does not count.
  api::ImageRgb8 im = solid(20, 10, 128, 128, 128);
  for (int v = 0; v < 10; ++v) {
    for (int u = 0; u < 10; ++u) im.at(u, v, 0) = 255, im.at(u, v, 1) = 128, im.at(u, v, 2) = 1;
  }
  const auto h = hue_histogram(im, mask);
  EXPECT_DOUBLE_EQ(h[1], 1.0);
}

TEST(HueHistogram, ThresholdsDecideWhichPixelsCount) {
  const api::ImageGray8 mask(8, 8, 1, 255);
  const auto pale = solid(8, 8, 200, 180, 180);  // saturation 0.1
  EXPECT_EQ(code_of([&] { (void)hue_histogram(pale, mask); }), ErrorCode::kNoSaturatedPixels);
  HueOptions lax;
  lax.min_saturation = 0.05;
  EXPECT_DOUBLE_EQ(hue_histogram(pale, mask, lax)[0], 1.0);
  const auto dark = solid(8, 8, 20, 0, 0);  // value 0.08
  EXPECT_EQ(code_of([&] { (void)hue_histogram(dark, mask); }), ErrorCode::kNoSaturatedPixels);
}

TEST(HueHistogram, BadInputGivesTypedErrors) {
  const auto im = solid(8, 8, 255, 0, 0);
  EXPECT_EQ(code_of([&] { (void)hue_histogram(im, api::ImageGray8(8, 8, 1, 0)); }),
            ErrorCode::kEmptyRegion);
  EXPECT_EQ(code_of([&] { (void)hue_histogram(im, api::ImageGray8(8, 7, 1, 255)); }),
            ErrorCode::kImageSize);
  EXPECT_EQ(code_of([&] {
              (void)hue_histogram(api::ImageGray8(8, 8, 1, 255), api::ImageGray8(8, 8, 1, 255));
            }),
            ErrorCode::kImageType);
  EXPECT_EQ(code_of([&] { (void)hue_histogram(api::ImageRgb8(), api::ImageGray8()); }),
            ErrorCode::kImageType);
  HueOptions bad;
  bad.min_saturation = 1.5;
  EXPECT_EQ(code_of([&] { (void)hue_histogram(im, api::ImageGray8(8, 8, 1, 255), bad); }),
            ErrorCode::kBadOption);
}

TEST(HueHistogram, RenderedObjectsPeakAtTheirColour) {
  const auto rig = sim::head_stereo_rig(280, 200);
  const auto cat = api::load_object_catalog(api::default_object_catalog_path());
  const sim::StereoRenderer renderer(rig, cat);
  sim::Scene scene;
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Eigen::Vector3d(-0.1, 0.1, 0);
  scene.objects.push_back({cat.index_of("soda"), p});
  p.translation() = Eigen::Vector3d(0.12, 0.1, 0);
  scene.objects.push_back({cat.index_of("bottle"), p});
  const auto f = renderer.render(scene, 7);
  const auto soda = hue_histogram(f.left, label_mask(f.ids, sim::kFirstObjectId));
  const auto bottle = hue_histogram(f.left, label_mask(f.ids, sim::kFirstObjectId + 1));
  EXPECT_GT(soda[0] + soda[11], 0.8);     // red
  EXPECT_GT(bottle[4] + bottle[3], 0.8);  // green (hue about 135 degrees)
}

TEST(Cch, CountsPairsWithinDmaxAndIsNormalised) {
  const std::vector<Eigen::Vector3d> palette{{1, 0, 0}, {0, 0, 1}};
  api::ImageRgb8 im = solid(30, 30, 255, 0, 0);
  for (int v = 0; v < 30; ++v) {
    for (int u = 15; u < 30; ++u) im.at(u, v, 0) = 0, im.at(u, v, 2) = 255;
  }
  // A region entirely in the red half: only (red, red) pairs.
  api::ImageGray8 left(30, 30, 1, 0);
  for (int v = 5; v < 25; ++v) {
    for (int u = 0; u < 14; ++u) left.at(u, v) = 255;
  }
  const auto a = region_cch(im, left, palette, 10);
  EXPECT_DOUBLE_EQ(a.counts[0], 1.0);
  // A region across the border: symmetric mixed pairs, equal halves give equal (r, r) and (b, b).
  api::ImageGray8 both(30, 30, 1, 0);
  for (int v = 5; v < 25; ++v) {
    for (int u = 5; u < 25; ++u) both.at(u, v) = 255;
  }
  const auto b = region_cch(im, both, palette, 10);
  EXPECT_NEAR(std::accumulate(b.counts.begin(), b.counts.end(), 0.0), 1.0, 1e-12);
  EXPECT_NEAR(b.counts[1], b.counts[2], 1e-12);
  EXPECT_NEAR(b.counts[0], b.counts[3], 1e-12);
  EXPECT_GT(b.counts[1], 0.05);
  // With d_max = 3 pairs across the border are rarer.
  const auto c = region_cch(im, both, palette, 3);
  EXPECT_LT(c.counts[1], b.counts[1]);
  EXPECT_NEAR(cch_intersection(a, a), 1.0, 1e-12);
  EXPECT_NEAR(cch_intersection(a, b), b.counts[0], 1e-12);
  EXPECT_EQ(code_of([&] { (void)region_cch(im, both, palette, 0.5); }), ErrorCode::kBadOption);
  EXPECT_EQ(code_of([&] { (void)region_cch(im, api::ImageGray8(30, 30, 1, 0), palette, 10); }),
            ErrorCode::kEmptyRegion);
}

TEST(KmeansPalette, FindsTheColoursOfAnImage) {
  api::ImageRgb8 im = solid(40, 40, 250, 10, 10);
  for (int v = 20; v < 40; ++v) {
    for (int u = 0; u < 40; ++u) im.at(u, v, 0) = 10, im.at(u, v, 1) = 200, im.at(u, v, 2) = 20;
  }
  const api::ImageGray8 none;
  const auto p = kmeans_palette({&im}, {&none}, 2, 3);
  ASSERT_EQ(p.size(), 2U);
  const bool order = p[0].x() > p[1].x();
  EXPECT_NEAR((p[order ? 0 : 1] - Eigen::Vector3d(250, 10, 10) / 255.0).norm(), 0, 1e-9);
  EXPECT_NEAR((p[order ? 1 : 0] - Eigen::Vector3d(10, 200, 20) / 255.0).norm(), 0, 1e-9);
  EXPECT_EQ(code_of([&] { (void)kmeans_palette({&im}, {&none}, 0, 3); }), ErrorCode::kBadOption);
}

// The scans' test image: sampled scene 31 rendered at 280x200, and a
// 6-colour palette of it.
struct ScanScene {
  sim::StereoFrame frame;
  std::vector<Eigen::Vector3d> palette;
};
ScanScene scan_scene() {
  const auto cat = api::load_object_catalog(api::default_object_catalog_path());
  const sim::StereoRenderer renderer(sim::head_stereo_rig(280, 200), cat);
  ScanScene s{renderer.render(sim::sample_scene(cat, 31), 31), {}};
  const api::ImageGray8 none;
  s.palette = kmeans_palette({&s.frame.left}, {&none}, 6, 1);
  return s;
}

TEST(CchScanner, MaskedScanCountsOnlyMaskPixels) {
  const auto [f, palette] = scan_scene();
  const auto object = label_mask(f.ids, sim::kFirstObjectId);
  const auto model = region_cch(f.left, object, palette);
  CchScanner scan(palette, 10, ScanOptions{24, 20, 7});
  scan.set_image(f.left, &object);
  VoteMatrix fast, slow;
  scan.votes(model, fast);
  scan.votes_naive(model, slow);
  ASSERT_EQ(fast.votes.size(), slow.votes.size());
  double peak = 0;
  for (int r = 0; r < fast.rows; ++r) {
    for (int c = 0; c < fast.cols; ++c) {
      EXPECT_NEAR(fast.at(c, r), slow.at(c, r), 1e-9);
      peak = std::max(peak, fast.at(c, r));
      // A window over no mask pixel has no pair: vote 0.
      bool any = false;
      for (int v = r * 7; v < r * 7 + 20 && !any; ++v) {
        for (int u = c * 7; u < c * 7 + 24 && !any; ++u) any = object.at(u, v) != 0;
      }
      if (!any) {
        EXPECT_EQ(fast.at(c, r), 0.0);
      }
    }
  }
  // A window inside the object sees only the object's pairs.
  EXPECT_GT(peak, 0.7);
  const api::ImageGray8 small(10, 10, 1, 255);
  EXPECT_EQ(code_of([&] { scan.set_image(f.left, &small); }), ErrorCode::kImageSize);
}

TEST(CchScanner, IncrementalVotesEqualTheNaiveOnes) {
  const auto [f, palette] = scan_scene();
  const auto model = region_cch(f.left, label_mask(f.ids, sim::kFirstObjectId), palette);
  CchScanner scan(palette, 10, ScanOptions{24, 20, 7});
  scan.set_image(f.left);
  VoteMatrix fast, slow;
  scan.votes(model, fast);
  scan.votes_naive(model, slow);
  ASSERT_EQ(fast.votes.size(), slow.votes.size());
  EXPECT_EQ(fast.cols, (280 - 24) / 7 + 1);
  EXPECT_EQ(fast.rows, (200 - 20) / 7 + 1);
  double spread = 0;
  for (std::size_t i = 0; i < fast.votes.size(); ++i) {
    EXPECT_NEAR(fast.votes[i], slow.votes[i], 1e-9) << i;
    spread = std::max(spread, std::abs(fast.votes[i] - fast.votes[0]));
  }
  EXPECT_GT(spread, 0.1);  // the votes are not all the same
  EXPECT_EQ(code_of([&] {
              CchScanner(palette, 10, ScanOptions{0, 20, 7});
            }),
            ErrorCode::kBadOption);
  EXPECT_EQ(code_of([&] { scan.set_image(api::ImageRgb8(10, 10, 3)); }), ErrorCode::kImageSize);
  api::ColourCooccurrence wrong;
  wrong.counts.assign(4, 0.25);
  EXPECT_EQ(code_of([&] { scan.votes(wrong, fast); }), ErrorCode::kBadOption);
}

TEST(Localise, GrowsFromThePeakAndTakesTheWeightedMean) {
  VoteMatrix m;
  m.cols = 10;
  m.rows = 8;
  m.scan = ScanOptions{5, 5, 2};
  m.votes.assign(80, 0.1);
  auto set = [&](int c, int r, double v) { m.votes[static_cast<std::size_t>(r * 10 + c)] = v; };
  set(4, 3, 1.0);
  set(5, 3, 1.0);
  set(9, 7, 0.55);  // not connected, below the peak
  const auto l = localise(m, 0.5);
  EXPECT_EQ(l.cells, 2);
  EXPECT_DOUBLE_EQ(l.peak_vote, 1.0);
  EXPECT_NEAR(l.pixel.x(), (m.window_centre(4, 3).x() + m.window_centre(5, 3).x()) / 2, 1e-12);
  EXPECT_NEAR(l.pixel.y(), m.window_centre(4, 3).y(), 1e-12);
  EXPECT_EQ(code_of([&] { (void)localise(m, 0.0); }), ErrorCode::kBadOption);
  EXPECT_EQ(code_of([&] { (void)localise(VoteMatrix{}, 0.5); }), ErrorCode::kBadOption);
}

TEST(Localise, SearchWindowsOfSeveralSizesFindAnObjectSeenSmaller) {
  // Grey scene with a 20x20 yellow object and, elsewhere, a 40x40 patch of
  // yellow and grey stripes 4 pixels wide. The model was taken from a 40x40
  // all-yellow view: a 40x40 window votes more for the stripes (half
  // yellow) than for the object (a quarter yellow), a 20x20 window most for the object.
  api::ImageRgb8 im = solid(160, 100, 128, 128, 128);
  auto paint = [&](int u0, int v0, int size, int stripe) {
    for (int v = v0; v < v0 + size; ++v) {
      for (int u = u0; u < u0 + size; ++u) {
        if (stripe == 0 || (u / stripe) % 2 == 0)
          im.at(u, v, 0) = 230, im.at(u, v, 1) = 200, im.at(u, v, 2) = 20;
      }
    }
  };
  paint(20, 30, 20, 0);
  paint(100, 40, 40, 4);
  const std::vector<Eigen::Vector3d> palette{{0.5, 0.5, 0.5}, {0.9, 0.78, 0.08}};
  const auto model =
      region_cch(solid(40, 40, 230, 200, 20), api::ImageGray8(40, 40, 1, 255), palette);
  CchScanner scanner(palette, 10);
  scanner.set_image(im);
  const ScanOptions window{40, 40, 2};
  VoteMatrix votes;
  const auto one = localise_over_scales(scanner, model, window, {1.0}, 0.6, votes);
  EXPECT_GT(one.pixel.x(), 100);  // the stripes
  VoteMatrix plain;
  scanner.set_scan(window);
  scanner.votes(model, plain);
  EXPECT_EQ(plain.votes, votes.votes);  // one scale: the window's own vote matrix
  EXPECT_EQ(localise(plain, 0.6).pixel, one.pixel);
  const auto many =
      localise_over_scales(scanner, model, window, {0.5, 0.71, 1.0, 1.41, 2.0}, 0.6, votes);
  EXPECT_LT((many.pixel - Eigen::Vector2d(29.5, 39.5)).norm(), 2.0);
  EXPECT_EQ(votes.scan.window_width, 20);
  EXPECT_EQ(scanner.scan().window_width, 20);
  EXPECT_GT(many.peak_vote, one.peak_vote);
  EXPECT_EQ(code_of([&] { (void)localise_over_scales(scanner, model, window, {}, 0.6, votes); }),
            ErrorCode::kBadOption);
  EXPECT_EQ(code_of([&] {
              (void)localise_over_scales(scanner, model, window, {1.0, -0.5}, 0.6, votes);
            }),
            ErrorCode::kBadOption);
}

TEST(Homography, MapsTheTablePlaneThroughFourCorrespondences) {
  const auto rig = sim::head_stereo_rig(280, 200);
  const Eigen::Isometry3d left_from_table = rig.table_from_left.inverse();
  auto screen = [&](double x, double y) {
    return rig.left.project(left_from_table * Eigen::Vector3d(x, y, 0));
  };
  const std::array<Eigen::Vector2d, 4> table{{{-0.3, -0.1}, {0.3, -0.1}, {0.3, 0.3}, {-0.3, 0.3}}};
  std::array<Eigen::Vector2d, 4> px;
  for (std::size_t i = 0; i < 4; ++i) px[i] = screen(table[i].x(), table[i].y());
  const auto h = homography_from_points(px, table);
  for (const auto& q :
       {Eigen::Vector2d(0.05, 0.12), Eigen::Vector2d(-0.2, 0.25), Eigen::Vector2d(0.17, -0.03)}) {
    EXPECT_LT((apply_homography(h, screen(q.x(), q.y())) - q).norm(), 1e-6);
  }
  std::array<Eigen::Vector2d, 4> line = px;
  line[2] = (px[0] + px[1]) / 2;
  EXPECT_EQ(code_of([&] { (void)homography_from_points(line, table); }), ErrorCode::kBadOption);
}

TEST(Pictures, ShowTheVoteMatrixHistogramsAndMasksAndSurviveAPngRoundTrip) {
  VoteMatrix m;
  m.cols = 10;
  m.rows = 8;
  m.scan = ScanOptions{8, 8, 4};
  m.votes.assign(80, 0.2);
  m.votes[3 * 10 + 6] = 0.9;
  const Eigen::Vector2d mark = m.window_centre(6, 3);
  const auto vp = vote_matrix_picture(m, 44, 36, &mark);
  ASSERT_EQ(vp.width, 44);
  ASSERT_EQ(vp.height, 36);
  const auto centre = m.window_centre(6, 3);
  const int cu = static_cast<int>(centre.x()) + 1, cv = static_cast<int>(centre.y()) + 1;
  EXPECT_EQ(vp.at(cu + 1, cv + 1, 0), 255);  // the peak cell is white
  EXPECT_EQ(vp.at(cu + 1, cv + 1, 2), 255);
  EXPECT_LT(vp.at(2, 2, 0), 255);  // a low cell is dark red
  EXPECT_EQ(vp.at(2, 2, 2), 0);
  EXPECT_EQ(vp.at(static_cast<int>(std::lround(mark.x())) + 3,
                  static_cast<int>(std::lround(mark.y())), 1),
            255);  // the cross

  std::array<double, api::kHueBins> h{};
  h[0] = 0.6;
  h[4] = 0.3;
  const auto hp = hue_histogram_picture(h, 10, 100);
  auto bar = [&](int b) {
    int n = 0;
    for (int v = 0; v < 100; ++v)
      n += hp.at(b * 10 + 5, v, 0) != 255 || hp.at(b * 10 + 5, v, 1) != 255 ||
                   hp.at(b * 10 + 5, v, 2) != 255
               ? 1
               : 0;
    return n;
  };
  EXPECT_EQ(bar(0), 100);
  EXPECT_EQ(bar(4), 50);
  EXPECT_EQ(bar(7), 0);
  EXPECT_GT(hp.at(5, 99, 0), 200);   // red bar
  EXPECT_GT(hp.at(45, 99, 1), 200);  // green bar

  api::ColourCooccurrence c;
  c.palette = {{1, 0, 0}, {0, 0, 1}};
  c.counts = {0.5, 0.25, 0.25, 0.0};
  const auto cp = cch_picture(c, 4);
  EXPECT_EQ(cp.width, 12);
  EXPECT_EQ(cp.at(5, 5, 0), 255);  // (0, 0): the largest
  EXPECT_EQ(cp.at(9, 9, 0), 0);    // (1, 1): none
  EXPECT_EQ(cp.at(5, 1, 0), 255);  // palette colour red on top
  EXPECT_EQ(cp.at(9, 1, 2), 255);  // blue

  const auto im = solid(6, 4, 100, 100, 100);
  api::ImageGray8 mask(6, 4, 1, 0);
  mask.at(1, 1) = 255;
  const auto mp = mask_picture(im, mask);
  EXPECT_GT(mp.at(1, 1, 0), mp.at(0, 0, 0));
  EXPECT_THROW((void)mask_picture(im, api::ImageGray8(5, 4, 1)), PerceptionError);
  EXPECT_THROW((void)vote_matrix_picture(VoteMatrix{}, 10, 10), PerceptionError);

  const std::string path =
      (std::filesystem::temp_directory_path() / "pbd_vote_matrix_test.png").string();
  write_image(vp, path);
  const auto back = read_image(path);
  std::filesystem::remove(path);
  EXPECT_EQ(back.data, vp.data);
}

}  // namespace
}  // namespace pbd::perception
