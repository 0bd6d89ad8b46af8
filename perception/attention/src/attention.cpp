#include "pbd/perception/attention/attention.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include "pbd/perception/objects/object_localisation.hpp"
#include "pbd/perception/objects/pictures.hpp"
#include "pbd/perception/scene/cloud.hpp"
#include "pbd/perception/scene/region_points.hpp"
#include "pbd/perception/stereo/calibration.hpp"

namespace pbd::perception {

// ---------------------------------------------------------------- library

ObjectLibrary train_object_library(const std::vector<const api::ImageRgb8*>& images,
                                   const std::vector<TrainingView>& views,
                                   const ObjectLibraryOptions& options,
                                   const std::vector<std::string>& exclude) {
  if (!(options.unknown_factor > 0)) {
    throw PerceptionError(ErrorCode::kBadOption, "unknown_factor",
                          std::to_string(options.unknown_factor), "must be > 0");
  }
  auto excluded = [&](const std::string& label) {
    return std::find(exclude.begin(), exclude.end(), label) != exclude.end();
  };
  std::vector<const api::ImageRgb8*> ims;
  std::vector<const api::ImageGray8*> masks;
  for (std::size_t i = 0; i < views.size(); ++i) {
    if (views[i].image >= images.size() || images[views[i].image] == nullptr) {
      throw PerceptionError(ErrorCode::kBadOption, "views[" + std::to_string(i) + "].image",
                            std::to_string(views[i].image),
                            "no such image (" + std::to_string(images.size()) + " given)");
    }
    if (excluded(views[i].label)) continue;
    ims.push_back(images[views[i].image]);
    masks.push_back(&views[i].mask);
  }
  if (ims.empty())
    throw PerceptionError(ErrorCode::kBadOption, "views", "0",
                          "no training view to build a library from");
  ObjectLibrary lib{kmeans_palette(ims, masks, options.colours, options.seed),
                    ObjectRecogniser{options.distance}, options.describe, 0};
  std::vector<api::ObjectModel> described;
  for (const auto& v : views) {
    if (excluded(v.label)) continue;
    if (v.shape_histogram.size() != v.shape_templates.size()) {
      throw PerceptionError(
          ErrorCode::kBadOption, "views.shape_templates", std::to_string(v.shape_templates.size()),
          "need one per shape histogram bin (" + std::to_string(v.shape_histogram.size()) + ")");
    }
    described.push_back(describe_region(*images[v.image], v.mask, lib.palette, options.describe));
    described.back().label = v.label;
    described.back().shape_histogram = v.shape_histogram;
    described.back().shape_templates = v.shape_templates;
    lib.recogniser.add_view(described.back());
  }
  lib.views = static_cast<int>(described.size());
  double own_max = 0;
  for (const auto& d : described) {
    for (const auto& m : lib.recogniser.models()) {
      if (m.label == d.label)
        own_max = std::max(own_max, model_distance(d, m, lib.recogniser.options()));
    }
  }
  RecognitionOptions ro = lib.recogniser.options();
  ro.max_distance = options.unknown_factor * own_max;
  ro.min_margin = options.min_margin;
  lib.recogniser.set_options(ro);
  return lib;
}

// ---------------------------------------------------------------- analyser

struct AttentionAnalyser::Impl {
  Impl(const api::StereoRig& r, const api::ObjectCatalog& catalog, ObjectLibrary lib,
       const AttentionOptions& o)
      : rig(r),
        library(std::move(lib)),
        options(o),
        depth(r, o.depth),
        segmenter(o.table),
        matcher(catalog.objects, o.templates),
        scanner(library.palette, library.describe.max_distance_px, o.scan) {
    for (const auto& t : catalog.objects) names.push_back(t.name);
    if (o.max_template_points < 10) {
      throw PerceptionError(ErrorCode::kBadOption, "max_template_points",
                            std::to_string(o.max_template_points), "must be >= 10");
    }
    if (!(o.hand_radius_m >= 0) || !(o.shape_relax >= 1) || !(o.shape_veto >= 1)) {
      throw PerceptionError(ErrorCode::kBadOption, "hand_radius_m",
                            std::to_string(o.hand_radius_m) + ", " + std::to_string(o.shape_relax) +
                                ", " + std::to_string(o.shape_veto),
                            "need hand_radius_m >= 0, shape_relax >= 1, shape_veto >= 1");
    }
    if (!(o.max_region_distance_m > 0)) {
      throw PerceptionError(ErrorCode::kBadOption, "max_region_distance_m",
                            std::to_string(o.max_region_distance_m), "must be > 0");
    }
    if (library.recogniser.models().empty())
      throw PerceptionError(ErrorCode::kBadOption, "library", "empty", "no stored object model");
    for (const auto& m : library.recogniser.models()) {
      if (!m.shape_templates.empty() && m.shape_templates != names) {
        throw PerceptionError(ErrorCode::kBadOption, "library", m.label,
                              "its shape histogram is over other templates than the catalogue's");
      }
    }
  }

  api::StereoRig rig;
  ObjectLibrary library;
  AttentionOptions options;
  std::vector<std::string> names;
  StereoDepth depth;
  TableSegmenter segmenter;
  TemplateMatcher matcher;
  CchScanner scanner;
  DepthFrame frame;
  PointCloud cloud;
  api::ImageGray8 eroded;
};

AttentionAnalyser::AttentionAnalyser(const api::StereoRig& rig, const api::ObjectCatalog& catalog,
                                     ObjectLibrary library, const AttentionOptions& options) {
  if (catalog.objects.empty())
    throw PerceptionError(ErrorCode::kBadOption, "catalog", "empty", "no object template");
  impl_ = std::make_unique<Impl>(rig, catalog, std::move(library), options);
}
AttentionAnalyser::~AttentionAnalyser() = default;
AttentionAnalyser::AttentionAnalyser(AttentionAnalyser&&) noexcept = default;
AttentionAnalyser& AttentionAnalyser::operator=(AttentionAnalyser&&) noexcept = default;

const api::StereoRig& AttentionAnalyser::rig() const noexcept { return impl_->rig; }
const ObjectLibrary& AttentionAnalyser::library() const noexcept { return impl_->library; }
const AttentionOptions& AttentionAnalyser::options() const noexcept { return impl_->options; }
const std::vector<std::string>& AttentionAnalyser::template_names() const noexcept {
  return impl_->names;
}

api::Result<AttentionResult, AttentionError> AttentionAnalyser::analyse(const api::ImageRgb8& left,
                                                                        const api::ImageRgb8& right,
                                                                        const Eigen::Vector3d& ap) {
  using R = api::Result<AttentionResult, AttentionError>;
  auto& s = *impl_;
  TableScene scene;
  try {
    scene = detail::segment_frame(s.depth, s.segmenter, s.rig, s.options.depth.max_range_m, left,
                                  right, s.frame, s.cloud);
  } catch (const PerceptionError& e) {
    return R::fail(AttentionError{AttentionFailure::kBadFrame, e.code(), e.what()});
  }

  // The region nearest the hand that stands on the table (a region floating
  // above it is the hand or arm itself): the least 3D distance from the AP
  // to one of its points that is not the hand (hand_radius_m, hand_below_m),
  // vertical offsets weighted down: the hand is above what it takes, and a
  // taller neighbour's top must not win over the object under the hand.
  constexpr double kVerticalWeight = 0.3;
  constexpr double kBackDepth = 0.05;  // m
  const Eigen::Vector3d camera = s.rig.table_from_left.translation();
  const double r2 = s.options.hand_radius_m * s.options.hand_radius_m;
  auto is_hand = [&](const Eigen::Vector3d& p) {
    return (r2 > 0 && (p - ap).squaredNorm() < r2) ||
           (s.options.hand_below_m >= 0 && p.z() > ap.z() - s.options.hand_below_m);
  };
  // Standing regions first; a floating one only when no standing region is
  // near (an object whose foot the hand already hides, merged with the hand).
  const ObjectRegion* best = nullptr;
  double best_d2 = std::numeric_limits<double>::infinity();
  const double limit2 = s.options.max_region_distance_m * s.options.max_region_distance_m;
  for (int pass = 0; pass < 2 && (best == nullptr || best_d2 > limit2); ++pass) {
    for (const auto& r : scene.objects) {
      if (detail::standing(r, scene.table, s.options.table.min_height_m, left.height) !=
          (pass == 0))
        continue;
      const Eigen::Vector3d gap = (r.extent.min() - ap).cwiseMax(ap - r.extent.max()).cwiseMax(0.0);
      const double gap_xy = std::max(0.0, gap.head<2>().norm() - kBackDepth);
      if (gap_xy * gap_xy + kVerticalWeight * kVerticalWeight * gap.z() * gap.z() >= best_d2)
        continue;
      for (int v = r.pixels.min().y(); v <= r.pixels.max().y(); ++v) {
        for (int u = r.pixels.min().x(); u <= r.pixels.max().x(); ++u) {
          if (r.mask.at(u, v) == 0 || !s.cloud.valid(u, v)) continue;
          const Eigen::Vector3d p = s.cloud.point(u, v).cast<double>();
          if (is_hand(p)) continue;
          // The camera sees the object's front; its back, up to kBackDepth
          // farther along the horizontal line of sight, is where a hand from
          // the other side closes.
          Eigen::Vector3d view(p.x() - camera.x(), p.y() - camera.y(), 0);
          const double vn = view.norm();
          Eigen::Vector3d q = p;
          if (vn > 1e-9) {
            view /= vn;
            q += std::clamp((ap - p).dot(view), 0.0, kBackDepth) * view;
          }
          const Eigen::Vector3d d = q - ap;
          const double d2 =
              d.head<2>().squaredNorm() + kVerticalWeight * kVerticalWeight * d.z() * d.z();
          if (d2 < best_d2) best_d2 = d2, best = &r;
        }
      }
    }
  }
  const double best_d = std::sqrt(best_d2);
  if (best == nullptr || best_d > s.options.max_region_distance_m) {
    return R::fail(AttentionError{
        AttentionFailure::kNoObject, ErrorCode::kEmptyRegion,
        best == nullptr
            ? "no object region on the table (" + std::to_string(scene.objects.size()) + " regions)"
            : "nearest object region is " + std::to_string(best_d) +
                  " m from the attention point (limit " +
                  std::to_string(s.options.max_region_distance_m) + " m)"});
  }

  AttentionResult res;
  res.regions = static_cast<int>(scene.objects.size());
  res.distance_m = best_d;
  res.region = *best;
  // Leave the hand out (when hand_radius_m / hand_below_m are set). The
  // extent, centroid and pixel box are those of what is left.
  {
    auto& r = res.region;
    Eigen::AlignedBox3d extent;
    Eigen::AlignedBox2i pixels;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::size_t n = 0;
    for (int v = r.pixels.min().y(); v <= r.pixels.max().y(); ++v) {
      for (int u = r.pixels.min().x(); u <= r.pixels.max().x(); ++u) {
        auto& m = r.mask.at(u, v);
        if (m == 0) continue;
        if (!s.cloud.valid(u, v)) continue;
        const Eigen::Vector3d p = s.cloud.point(u, v).cast<double>();
        if (is_hand(p)) {
          m = 0;
          continue;
        }
        extent.extend(p);
        pixels.extend(Eigen::Vector2i(u, v));
        sum += p;
        ++n;
      }
    }
    if (n < 10) {
      return R::fail(AttentionError{AttentionFailure::kNoObject, ErrorCode::kEmptyRegion,
                                    "the region nearest the attention point is the hand (" +
                                        std::to_string(n) + " points left)"});
    }
    r.extent = extent;
    r.pixels = pixels;
    r.centroid = sum / static_cast<double>(n);
    r.points = n;
  }
  try {
    const bool eroded = s.options.erode_px > 0 &&
                        detail::erode_mask(res.region.mask, s.options.erode_px, s.eroded) >= 50;
    res.model = describe_region(left, eroded ? s.eroded : res.region.mask, s.library.palette,
                                s.library.describe);
  } catch (const PerceptionError& e) {
    return R::fail(AttentionError{AttentionFailure::kNoObject, e.code(), e.what()});
  }
  const Eigen::Vector3d lo = res.region.extent.min(), hi = res.region.extent.max();
  const Eigen::Vector2d centre = (lo.head<2>() + hi.head<2>()) / 2;
  const double plane_z = detail::on_plane(scene.table, centre).z();
  res.model.dimensions =
      Eigen::Vector3d(hi.x() - lo.x(), hi.y() - lo.y(), std::max(0.0, hi.z() - plane_z));

  // Shape histogram: every template aligned to the region's points.
  std::vector<TemplateMatch> matches;
  try {
    ObjectLocalisationOptions fit;
    fit.max_template_points = s.options.max_template_points;
    fit.min_height_m = s.options.table.min_height_m;
    matches = shape_matches(s.matcher, res.region, scene, s.cloud, s.rig, fit);
  } catch (const PerceptionError& e) {
    return R::fail(AttentionError{AttentionFailure::kNoObject, e.code(), e.what()});
  }
  for (std::size_t k = 0; k < matches.size(); ++k) {
    res.model.shape_histogram.push_back(matches[k].likelihood);
    res.model.shape_templates.push_back(s.names[k]);
    if (matches[k].likelihood < matches[res.best_shape].likelihood) res.best_shape = k;
  }

  // Recognition by the colour histograms against the stored models.
  res.recognition = s.library.recogniser.recognise(res.model);
  res.model.label = res.recognition.label;
  // Shape check: the colour's label must not be a much worse shape than the
  // best template; an "unknown" becomes the best template's label when that
  // label is one of the two nearest in colour and within shape_relax times
  // the colour threshold, or within the threshold itself.
  const auto& ranked = res.recognition.ranked;
  const double best_like = matches[res.best_shape].likelihood;
  const double max_d = s.library.recogniser.options().max_distance;
  if (res.model.label != kUnknownLabel) {
    const auto sit = std::find(s.names.begin(), s.names.end(), res.model.label);
    if (sit != s.names.end() &&
        matches[static_cast<std::size_t>(sit - s.names.begin())].likelihood >
            s.options.shape_veto * best_like) {
      res.model.label = kUnknownLabel;
    }
  } else {
    const std::string& shape_label = s.names[res.best_shape];
    // The best template's label: among the two nearest in colour within the
    // relaxed limit, or anywhere in the ranking within the plain limit (its
    // colour is one of the object's, and the shape says which).
    for (std::size_t r = 0; r < ranked.size(); ++r) {
      const double limit = r < 2 ? s.options.shape_relax * max_d : max_d;
      if (ranked[r].label == shape_label && ranked[r].distance <= limit)
        res.model.label = shape_label;
    }
    if (res.model.label == kUnknownLabel && s.options.clear_winner_ratio > 0 &&
        ranked.size() >= 2 && ranked[0].distance <= s.options.shape_relax * max_d &&
        ranked[0].distance <= s.options.clear_winner_ratio * ranked[1].distance) {
      const auto sit = std::find(s.names.begin(), s.names.end(), ranked[0].label);
      if (sit != s.names.end() &&
          matches[static_cast<std::size_t>(sit - s.names.begin())].likelihood <=
              s.options.shape_veto * best_like) {
        res.model.label = ranked[0].label;
      }
    }
  }
  res.recognition.label = res.model.label;
  res.position = Eigen::Vector3d(centre.x(), centre.y(), plane_z);
  const auto it = std::find(s.names.begin(), s.names.end(), res.model.label);
  if (it != s.names.end()) {
    const auto& m = matches[static_cast<std::size_t>(it - s.names.begin())];
    res.position = m.table_from_object.translation();
    const Eigen::Matrix3d rot = m.table_from_object.linear();
    res.yaw = std::atan2(rot(1, 0), rot(0, 0));
    const auto& models = s.library.recogniser.models();
    const auto mit = std::find_if(models.begin(), models.end(), [&](const api::ObjectModel& o) {
      return o.label == res.model.label;
    });
    if (mit != models.end() && left.width >= s.options.scan.window_width &&
        left.height >= s.options.scan.window_height) {
      s.scanner.set_image(left);
      s.scanner.votes(mit->cch, res.votes);
      res.localisation = localise(res.votes, s.options.grow_fraction);
    }
  }
  return R::ok(std::move(res));
}

AttentionPictures AttentionAnalyser::write_pictures(const AttentionResult& r,
                                                    const api::ImageRgb8& left,
                                                    const std::string& dir) const {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw PerceptionError(ErrorCode::kIo, "dir", dir, "cannot create: " + ec.message());
  AttentionPictures out;
  auto put = [&](const api::ImageRgb8& im, const std::string& name) {
    write_image(im, (std::filesystem::path(dir) / name).string());
    out.files.push_back(name);
  };
  put(left, "frame.png");
  put(mask_picture(left, r.region.mask), "mask.png");
  put(hue_histogram_picture(r.model.hue_histogram), "hue.png");
  put(cch_picture(r.model.cch), "cch.png");
  if (!r.model.shape_histogram.empty())
    put(shape_histogram_picture(r.model.shape_histogram), "shape.png");
  if (!r.votes.votes.empty())
    put(vote_matrix_picture(r.votes, left.width, left.height, &r.localisation.pixel), "votes.png");
  return out;
}

api::ImageRgb8 shape_histogram_picture(const std::vector<double>& h, int bar_width, int height) {
  if (h.empty() || bar_width < 1 || height < 1) {
    throw PerceptionError(ErrorCode::kBadOption, "histogram",
                          std::to_string(h.size()) + " bins, bar " + std::to_string(bar_width),
                          "need a bin and positive sizes");
  }
  api::ImageRgb8 im(bar_width * static_cast<int>(h.size()), height, 3, 255);
  const double peak = std::max(1e-12, *std::max_element(h.begin(), h.end()));
  const auto best = static_cast<std::size_t>(std::min_element(h.begin(), h.end()) - h.begin());
  for (std::size_t b = 0; b < h.size(); ++b) {
    // Higher bar = better match (lower likelihood); at least one pixel so every template shows.
    const int bar = std::max(1, static_cast<int>(std::lround((1 - h[b] / peak) * height)));
    const std::uint8_t g = b == best ? 40 : 150;
    for (int v = height - bar; v < height; ++v) {
      for (int u = static_cast<int>(b) * bar_width + 1; u < static_cast<int>(b + 1) * bar_width - 1;
           ++u) {
        im.at(u, v, 0) = g, im.at(u, v, 1) = g, im.at(u, v, 2) = static_cast<std::uint8_t>(g + 60);
      }
    }
  }
  return im;
}

}  // namespace pbd::perception
