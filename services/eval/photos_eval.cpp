#include "photos_eval.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "objects_eval.hpp"
#include "pbd/api/error.hpp"
#include "pbd/api/objects.hpp"
#include "pbd/perception/objects/colour_histograms.hpp"
#include "pbd/perception/objects/object_recognition.hpp"
#include "pbd/perception/objects/pictures.hpp"
#include "pbd/perception/stereo/calibration.hpp"

namespace pbd::eval {
namespace {

// Mean of each factor x factor block: the scanner's integral images are
// palette^2 integers per pixel, which a full-size photograph does not need.
api::ImageRgb8 shrink(const api::ImageRgb8& im, int factor) {
  if (factor <= 1) return im;
  api::ImageRgb8 out(im.width / factor, im.height / factor, 3, 0);
  for (int v = 0; v < out.height; ++v) {
    for (int u = 0; u < out.width; ++u) {
      for (int c = 0; c < 3; ++c) {
        int sum = 0;
        for (int dv = 0; dv < factor; ++dv) {
          for (int du = 0; du < factor; ++du) sum += im.at(u * factor + du, v * factor + dv, c);
        }
        out.at(u, v, c) = static_cast<std::uint8_t>(sum / (factor * factor));
      }
    }
  }
  return out;
}

// The 3x3 matrix in the <data> element of an OpenCV FileStorage XML file.
Eigen::Matrix3d read_cv_matrix(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw api::InputError("homography_file", path, "cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const auto a = text.find("<data>"), b = text.find("</data>");
  if (a == std::string::npos || b == std::string::npos)
    throw api::InputError("homography_file", path, "no <data> element");
  std::istringstream nums(text.substr(a + 6, b - a - 6));
  Eigen::Matrix3d h;
  for (int i = 0; i < 9; ++i) {
    if (!(nums >> h(i / 3, i % 3)))
      throw api::InputError("homography_file", path, "fewer than 9 numbers");
  }
  return h;
}

// Ground truth of a pair: model pixel (full resolution) -> scene pixel.
struct Truth {
  bool homography = true;
  Eigen::Matrix3d h = Eigen::Matrix3d::Identity();
  api::ImageGray8 disparity;  // model-image disparity, pixels x scale (0: unknown)
  double scale = 1;
  // Scene pixel of model pixel (x, y); false where the truth does not know it.
  bool map(double x, double y, Eigen::Vector2d& out) const {
    if (homography) {
      out = perception::apply_homography(h, Eigen::Vector2d(x, y));
      return true;
    }
    const int u = static_cast<int>(std::lround(x)), v = static_cast<int>(std::lround(y));
    if (u < 0 || v < 0 || u >= disparity.width || v >= disparity.height || disparity.at(u, v) == 0)
      return false;
    out = Eigen::Vector2d(x - disparity.at(u, v) * scale, y);
    return true;
  }
};

struct Box {
  std::string name;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // full resolution, inclusive-exclusive
};

// Where the truth puts the box: the homography of its centre, or its centre
// shifted by the median known disparity inside it.
Eigen::Vector2d true_position(const Truth& t, const Box& b) {
  const Eigen::Vector2d c((b.x0 + b.x1 - 1) / 2.0, (b.y0 + b.y1 - 1) / 2.0);
  if (t.homography) return perception::apply_homography(t.h, c);
  std::vector<double> shifts;
  for (int y = b.y0; y < b.y1; ++y) {
    for (int x = b.x0; x < b.x1; ++x) {
      Eigen::Vector2d q;
      if (t.map(x, y, q)) shifts.push_back(x - q.x());
    }
  }
  if (shifts.empty()) throw api::InputError("box", b.name, "no known disparity inside the box");
  std::nth_element(shifts.begin(), shifts.begin() + static_cast<std::ptrdiff_t>(shifts.size() / 2),
                   shifts.end());
  return c - Eigen::Vector2d(shifts[shifts.size() / 2], 0);
}

// Mean |model(p) - scene(T(p) + offset)| over the box (every 2nd pixel).
double residual(const api::ImageRgb8& model, const api::ImageRgb8& scene, const Truth& t,
                const Box& b, const Eigen::Vector2d& offset) {
  double sum = 0;
  std::size_t n = 0;
  for (int y = b.y0; y < b.y1; y += 2) {
    for (int x = b.x0; x < b.x1; x += 2) {
      Eigen::Vector2d q;
      if (!t.map(x, y, q)) continue;
      q += offset;
      const int u = static_cast<int>(std::lround(q.x())), v = static_cast<int>(std::lround(q.y()));
      if (u < 0 || v < 0 || u >= scene.width || v >= scene.height) continue;
      for (int c = 0; c < 3; ++c) sum += std::abs(model.at(x, y, c) - scene.at(u, v, c));
      n += 3;
    }
  }
  return n ? sum / static_cast<double>(n) : 255.0;
}

nlohmann::json read_annotations(const PhotoEvalOptions& o) {
  const std::string path = o.annotations.empty()
                               ? api::default_data_dir() + "/photos/opencv_samples.json"
                               : o.annotations;
  std::ifstream in(path);
  if (!in) throw api::InputError("annotations", path, "cannot be read");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw api::InputError("annotations", path, e.what());
  }
}

Truth read_truth(const nlohmann::json& tj, const std::string& images_dir) {
  Truth truth;
  if (tj.contains("homography_file")) {
    truth.h = read_cv_matrix(images_dir + "/" + tj.at("homography_file").get<std::string>());
  } else {
    truth.homography = false;
    truth.disparity =
        perception::read_image(images_dir + "/" + tj.at("disparity_file").get<std::string>(), true);
    truth.scale = tj.value("disparity_scale", 1.0);
  }
  return truth;
}

/// One annotated pair of photographs: the model and scene photographs
/// (full size and shrunk by `f`), the truth and the marked boxes.
struct PhotoPair {
  std::string name;
  api::ImageRgb8 model_full, scene_full, model, scene;
  int f = 1;
  Truth truth;
  std::vector<Box> boxes;

  /// The box's pixels in the shrunk model photograph.
  [[nodiscard]] api::ImageGray8 box_mask(const Box& b) const {
    api::ImageGray8 m(model.width, model.height, 1, 0);
    for (int v = b.y0 / f; v < std::min(model.height, b.y1 / f); ++v) {
      for (int u = b.x0 / f; u < std::min(model.width, b.x1 / f); ++u) m.at(u, v) = 255;
    }
    return m;
  }
  /// The object's true region in the (shrunk) scene: the box's pixels
  /// mapped by the truth.
  [[nodiscard]] api::ImageGray8 scene_mask(const Box& b) const {
    api::ImageGray8 mask(scene.width, scene.height, 1, 0);
    for (int y = b.y0; y < b.y1; ++y) {
      for (int x = b.x0; x < b.x1; ++x) {
        Eigen::Vector2d q;
        if (!truth.map(x, y, q)) continue;
        const int u = static_cast<int>(q.x() / f), v = static_cast<int>(q.y() / f);
        if (u >= 0 && v >= 0 && u < scene.width && v < scene.height) mask.at(u, v) = 255;
      }
    }
    return mask;
  }
};

PhotoPair read_pair(const PhotoEvalOptions& o, const nlohmann::json& pj) {
  PhotoPair p;
  p.name = pj.at("name").get<std::string>();
  p.model_full =
      perception::read_image(o.images_dir + "/" + pj.at("model_image").get<std::string>());
  p.scene_full =
      perception::read_image(o.images_dir + "/" + pj.at("scene_image").get<std::string>());
  p.f = pj.value("shrink", 1);
  const int f = p.f;
  if (f < 1 || f > 16) throw api::InputError("shrink", std::to_string(f), "must be 1-16");
  p.model = shrink(p.model_full, f);
  p.scene = shrink(p.scene_full, f);
  p.truth = read_truth(pj.at("truth"), o.images_dir);
  for (const auto& bj : pj.at("objects")) {
    Box b{bj.at("name"), bj.at("box")[0], bj.at("box")[1], bj.at("box")[2], bj.at("box")[3]};
    if (b.x0 < 0 || b.y0 < 0 || b.x1 > p.model_full.width || b.y1 > p.model_full.height ||
        b.x1 - b.x0 < 2 * f || b.y1 - b.y0 < 2 * f) {
      throw api::InputError("box", b.name, "outside the model photograph or too small");
    }
    p.boxes.push_back(b);
  }
  return p;
}

/// Localises and recognises each box of `p` in its scene photograph.
void evaluate_pair(const PhotoEvalOptions& o, const PhotoPair& p,
                   std::vector<PhotoObjectResult>& out) {
  const int f = p.f;
  // Palette over the whole model photograph; one model per box.
  const api::ImageGray8 all;
  const auto palette = perception::kmeans_palette({&p.model}, {&all}, o.colours, 5000);
  perception::ObjectRecogniser rec(perception::RecognitionOptions{1, 1, 1e9, 1.0});
  std::vector<api::ObjectModel> models;
  for (const auto& b : p.boxes) {
    models.push_back(perception::describe_region(p.model, p.box_mask(b), palette));
    models.back().label = b.name;
    rec.add_view(models.back());
  }
  perception::CchScanner scanner(palette, 10.0);
  scanner.set_image(p.scene);
  perception::VoteMatrix votes;
  for (std::size_t k = 0; k < p.boxes.size(); ++k) {
    const auto& b = p.boxes[k];
    PhotoObjectResult r;
    r.pair = p.name;
    r.object = b.name;
    r.box_px = std::hypot(b.x1 - b.x0, b.y1 - b.y0);
    const perception::ScanOptions box_window{(b.x1 - b.x0) / f, (b.y1 - b.y0) / f, o.step};
    const auto loc = perception::localise_over_scales(scanner, models[k].cch, box_window, o.scales,
                                                      o.grow_fraction, votes);
    r.window_scale = static_cast<double>(votes.scan.window_width) / box_window.window_width;
    const Eigen::Vector2d truth_px = true_position(p.truth, b);
    auto error = [&](const perception::Localisation& l) {
      return ((l.pixel.array() + 0.5) * f - 0.5 - truth_px.array()).matrix().norm();
    };
    r.error_px = error(loc);
    {
      perception::VoteMatrix box_votes;
      r.box_window_error_px = error(perception::localise_over_scales(
          scanner, models[k].cch, box_window, {1.0}, o.grow_fraction, box_votes));
    }
    const api::ImageGray8 scene_mask = p.scene_mask(b);
    r.recognised = rec.recognise(perception::describe_region(p.scene, scene_mask, palette)).label;
    r.truth_residual = residual(p.model_full, p.scene_full, p.truth, b, Eigen::Vector2d::Zero());
    r.shifted_residual =
        residual(p.model_full, p.scene_full, p.truth, b, Eigen::Vector2d((b.x1 - b.x0) / 4.0, 0));
    if (!o.pictures_dir.empty()) {
      const std::string stem = o.pictures_dir + "/" + p.name + "_" + b.name;
      perception::write_image(
          perception::vote_matrix_picture(votes, p.scene.width, p.scene.height, &loc.pixel),
          stem + "_votes.png");
      perception::write_image(perception::mask_picture(p.model, p.box_mask(b)),
                              stem + "_model.png");
      perception::write_image(perception::mask_picture(p.scene, scene_mask),
                              stem + "_scene_truth.png");
    }
    out.push_back(r);
  }
}

}  // namespace

std::vector<PhotoObjectResult> evaluate_photos(const PhotoEvalOptions& o) {
  if (!o.pictures_dir.empty()) std::filesystem::create_directories(o.pictures_dir);
  const nlohmann::json doc = read_annotations(o);
  std::vector<PhotoObjectResult> out;
  for (const auto& pj : doc.at("pairs")) evaluate_pair(o, read_pair(o, pj), out);
  return out;
}

int eval_photos(const PhotoEvalOptions& o) {
  const auto rs = evaluate_photos(o);
  std::printf(
      "photos: real colour photographs (%s), CCH of a hand-marked box in the model photograph "
      "localised in the scene photograph\n",
      o.images_dir.c_str());
  int right = 0;
  std::vector<double> errors, relative, box_errors, box_relative;
  for (const auto& r : rs) {
    box_errors.push_back(r.box_window_error_px);
    box_relative.push_back(r.box_window_error_px / r.box_px);
    std::printf(
        "  %-9s %-14s error %6.1f px (%.2f of its box diagonal %.0f px, window %.2f x box; box "
        "window alone %.1f px); recognised as %-14s truth check: residual %.0f vs %.0f shifted\n",
        r.pair.c_str(), r.object.c_str(), r.error_px, r.error_px / r.box_px, r.box_px,
        r.window_scale, r.box_window_error_px, r.recognised.c_str(), r.truth_residual,
        r.shifted_residual);
    right += r.recognised == r.object ? 1 : 0;
    errors.push_back(r.error_px);
    relative.push_back(r.error_px / r.box_px);
  }
  const auto q = quantiles(errors);
  std::printf(
      "  localisation: %zu objects, median %.1f px, p90 %.1f px, max %.1f px; within a quarter of "
      "the box diagonal %.0f %%\n",
      rs.size(), q[0], q[1], q[2], 100 * ObjectEvalResult::fraction_within(relative, 0.25));
  const auto bq = quantiles(box_errors);
  std::printf(
      "  baseline: the model box's window alone: median %.1f px, p90 %.1f px, max %.1f px; within "
      "a quarter of the box diagonal %.0f %%\n",
      bq[0], bq[1], bq[2], 100 * ObjectEvalResult::fraction_within(box_relative, 0.25));
  std::printf(
      "  recognition of the true scene regions (nearest of the pair's models): %d of %zu right\n",
      right, rs.size());
  return 0;
}

}  // namespace pbd::eval
