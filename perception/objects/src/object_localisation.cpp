#include "pbd/perception/objects/object_localisation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <utility>

#include "pbd/perception/error/error.hpp"
#include "pbd/perception/scene/region_points.hpp"

namespace pbd::perception {

Eigen::Matrix3d plane_homography(const api::StereoRig& rig, double z_m) {
  // Four points of the plane spread over the view (the table's working
  // area); any four in general position give the same H.
  const Eigen::Isometry3d left_from_table = rig.table_from_left.inverse();
  const std::array<Eigen::Vector2d, 4> table{
      {{-0.3, -0.12}, {0.3, -0.12}, {0.3, 0.3}, {-0.3, 0.3}}};
  std::array<Eigen::Vector2d, 4> px;
  for (std::size_t i = 0; i < 4; ++i)
    px[i] = rig.left.project(left_from_table * Eigen::Vector3d(table[i].x(), table[i].y(), z_m));
  return homography_from_points(px, table);
}

namespace {

// True when the camera could not have seen the table under the lowest
// points of `r`: most of their feet (dropped to the plane) are behind
// something nearer, outside the image or without depth. An object behind a
// nearer one shows only its upper part and floats in the cloud; a hand or
// arm over the bare table does not hide the table under it.
bool foot_hidden(const ObjectRegion& r, const TableScene& scene, const PointCloud& cloud,
                 const TemplateMatcher::Observable& seen) {
  std::vector<Eigen::Vector3d> points;
  detail::region_points(cloud, r, 2000, points);
  const double low = scene.table.height(r.extent.min()) + 0.01;
  int feet = 0, hidden = 0;
  for (const auto& p : points) {
    if (scene.table.height(p) > low) continue;
    ++feet;
    hidden += seen(detail::on_plane(scene.table, p.head<2>())) ? 0 : 1;
  }
  return feet > 0 && 2 * hidden > feet;
}

// A region that stands on the table or has its foot hidden is an object
// seen whole or behind another; a floating one may be the hand or the arm
// (detail::standing, foot_hidden()).
bool on_table(const ObjectRegion& r, const TableScene& scene, const PointCloud& cloud,
              const TemplateMatcher::Observable& seen, const ObjectLocalisationOptions& o) {
  return detail::standing(r, scene.table, o.min_height_m, r.mask.height) ||
         foot_hidden(r, scene, cloud, seen);
}

void check_size(const TableScene& scene, int width, int height) {
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    const auto& m = scene.objects[k].mask;
    if (m.width != width || m.height != height || m.data.size() != m.pixels()) {
      throw PerceptionError(ErrorCode::kImageSize, "scene.objects[" + std::to_string(k) + "].mask",
                            std::to_string(m.width) + "x" + std::to_string(m.height),
                            "need " + std::to_string(width) + "x" + std::to_string(height));
    }
  }
}

// Height and footprint radius of a template, from its surface samples, m.
std::pair<double, double> template_size(const TemplateSurface& t) {
  double top = 0, radius = 0;
  for (const auto& p : t.points)
    top = std::max(top, p.z()), radius = std::max(radius, p.head<2>().norm());
  return {top, radius};
}

// Starts of a template of footprint `radius` on `region`: the middle of the
// region's extent is the object itself when the region is that object
// alone. A region narrower than the template's footprint may be the object
// cut short (by an occluder, the image border or the image columns the
// right camera does not see): starts with the footprint flush with each
// side of the extent too.
std::vector<Eigen::Vector3d> region_starts(const ObjectRegion& region, const TableScene& scene,
                                           double radius) {
  const Eigen::Vector3d box_start = detail::on_plane(
      scene.table, (region.extent.min().head<2>() + region.extent.max().head<2>()) / 2);
  std::vector<Eigen::Vector3d> out{box_start};
  for (int axis = 0; axis < 2; ++axis) {
    if (region.extent.sizes()(axis) >= 2 * radius) continue;
    for (const double edge :
         {region.extent.min()(axis) + radius, region.extent.max()(axis) - radius}) {
      Eigen::Vector2d xy = box_start.head<2>();
      xy(axis) = edge;
      out.push_back(detail::on_plane(scene.table, xy));
    }
  }
  return out;
}

void check_mask(const api::ImageGray8& mask, const PointCloud& cloud, const char* field) {
  if (mask.width != cloud.width() || mask.height != cloud.height()) {
    throw PerceptionError(ErrorCode::kImageSize, field,
                          std::to_string(mask.width) + "x" + std::to_string(mask.height),
                          "differs from the cloud's " + std::to_string(cloud.width()) + "x" +
                              std::to_string(cloud.height()));
  }
}

void check_fit(const TemplateMatcher& matcher, std::size_t template_index,
               const ObjectLocalisationOptions& o) {
  if (template_index >= matcher.templates().size()) {
    throw PerceptionError(ErrorCode::kBadOption, "template_index", std::to_string(template_index),
                          "only " + std::to_string(matcher.templates().size()) + " templates");
  }
  if (!(o.crop_margin_m > 0))
    throw PerceptionError(ErrorCode::kBadOption, "crop_margin_m", std::to_string(o.crop_margin_m),
                          "must be > 0");
  if (o.max_template_points < 10) {
    throw PerceptionError(ErrorCode::kBadOption, "max_template_points",
                          std::to_string(o.max_template_points), "must be >= 10");
  }
}

void check_doubt_options(const ObjectLocalisationOptions& o) {
  if (!(o.support_tolerance_m > 0)) {
    throw PerceptionError(ErrorCode::kBadOption, "support_tolerance_m",
                          std::to_string(o.support_tolerance_m), "must be > 0");
  }
  using Field = std::pair<const char*, double>;
  for (const auto& [name, value] : {Field{"min_seen_fraction", o.min_seen_fraction},
                                    Field{"max_through_fraction", o.max_through_fraction}}) {
    if (!(value >= 0 && value <= 1))
      throw PerceptionError(ErrorCode::kBadOption, name, std::to_string(value),
                            "must be in [0, 1]");
  }
  if (!(o.max_fit_rmse_m > 0))
    throw PerceptionError(ErrorCode::kBadOption, "max_fit_rmse_m", std::to_string(o.max_fit_rmse_m),
                          "must be > 0");
  if (!(o.rival_vote_tie >= 0 && o.rival_vote_tie < 1)) {
    throw PerceptionError(ErrorCode::kBadOption, "rival_vote_tie", std::to_string(o.rival_vote_tie),
                          "must be in [0, 1)");
  }
  if (!(o.rival_colour_tie >= 0))
    throw PerceptionError(ErrorCode::kBadOption, "rival_colour_tie",
                          std::to_string(o.rival_colour_tie), "must be >= 0");
  if (!(o.rival_colour_ratio >= 0 && o.rival_colour_ratio <= 1)) {
    throw PerceptionError(ErrorCode::kBadOption, "rival_colour_ratio",
                          std::to_string(o.rival_colour_ratio), "must be in [0, 1]");
  }
  if (!(o.rival_near_vote_tie >= 0 && o.rival_near_vote_tie < 1)) {
    throw PerceptionError(ErrorCode::kBadOption, "rival_near_vote_tie",
                          std::to_string(o.rival_near_vote_tie), "must be in [0, 1)");
  }
}

void check_slide_options(const ObjectLocalisationOptions& o) {
  if (!(o.slide_start > 0 && o.slide_start <= 1)) {
    throw PerceptionError(ErrorCode::kBadOption, "slide_start", std::to_string(o.slide_start),
                          "must be in (0, 1]");
  }
  if (!(o.ambiguity_m > 0))
    throw PerceptionError(ErrorCode::kBadOption, "ambiguity_m", std::to_string(o.ambiguity_m),
                          "must be > 0");
  if (!(o.slide_gain >= 0))
    throw PerceptionError(ErrorCode::kBadOption, "slide_gain", std::to_string(o.slide_gain),
                          "must be >= 0 (infinity: no search)");
}

}  // namespace

// A template this much longer than wide (horizontally) can slide along its
// long side where the image does not show an end; each end must show this
// many seen samples.
constexpr double kElongated = 1.5;
constexpr int kEndSeen = 4;

FitSupport fit_support(const TemplateSurface& t, const Eigen::Isometry3d& table_from_object,
                       const api::StereoRig& rig, const PointCloud& cloud, double tolerance_m) {
  if (!(tolerance_m > 0))
    throw PerceptionError(ErrorCode::kBadOption, "tolerance_m", std::to_string(tolerance_m),
                          "must be > 0");
  if (t.normals.size() != t.points.size()) {
    throw PerceptionError(ErrorCode::kBadOption, "template.normals",
                          std::to_string(t.normals.size()),
                          "need one per point (" + std::to_string(t.points.size()) + ")");
  }
  const Eigen::Isometry3d left_from_table = rig.table_from_left.inverse();
  const Eigen::Vector3d camera = rig.table_from_left.translation();
  // About as many samples as the likelihood scores (TemplateMatchOptions::score_points).
  const std::size_t stride = std::max<std::size_t>(1, t.points.size() / 600);
  FitSupport s;
  double top = 0;
  for (const auto& p : t.points) top = std::max(top, p.z());
  const Eigen::Vector3d middle =
      left_from_table * (table_from_object * Eigen::Vector3d(0, 0, top / 2));
  if (middle.z() > 0) {
    const Eigen::Vector2d px = rig.left.project(middle);
    const int u = static_cast<int>(std::lround(px.x()));
    for (int v = 0; u >= 0 && u < cloud.width() && v < cloud.height() && !s.middle_shown; ++v)
      s.middle_shown = cloud.valid(u, v);
    s.middle_shown = s.middle_shown && px.y() >= 0 && px.y() <= cloud.height() - 1;
  }
  // An elongated template's long horizontal axis (object frame), and its
  // ends: the outer quarters along it.
  Eigen::Vector2d lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
  for (const auto& p : t.points) {
    lo = lo.cwiseMin(p.head<2>());
    hi = hi.cwiseMax(p.head<2>());
  }
  const Eigen::Vector2d extent = hi - lo;
  const int axis = extent.x() >= extent.y() ? 0 : 1;
  const bool elongated = extent[axis] >= kElongated * extent[1 - axis];
  int end_seen[2] = {0, 0};
  for (std::size_t k = 0; k < t.points.size(); k += stride) {
    const Eigen::Vector3d p = table_from_object * t.points[k];
    if (p.z() < 0.005 || (table_from_object.linear() * t.normals[k]).dot(camera - p) <= 0) continue;
    const Eigen::Vector3d c = left_from_table * p;
    if (c.z() <= 0) continue;
    const Eigen::Vector2d px = rig.left.project(c);
    const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
    if (u < 0 || v < 0 || u >= cloud.width() || v >= cloud.height() || !cloud.valid(u, v)) continue;
    ++s.facing;
    const double z = (left_from_table * cloud.point(u, v).cast<double>()).z();
    if (z < c.z() - tolerance_m)
      ++s.hidden;
    else if (z > c.z() + tolerance_m)
      ++s.through;
    else {
      ++s.seen;
      const double along = (t.points[k][axis] - lo[axis]) / extent[axis];
      if (along < 0.25) ++end_seen[0];
      if (along > 0.75) ++end_seen[1];
    }
  }
  s.ends_seen = !elongated || (end_seen[0] >= kEndSeen && end_seen[1] >= kEndSeen);
  return s;
}

LocationDoubt fit_doubt(const TemplateMatch& m, const FitSupport& s,
                        const ObjectLocalisationOptions& o) {
  check_doubt_options(o);
  if (s.through_fraction() > o.max_through_fraction) return LocationDoubt::kContradicted;
  if (s.seen_fraction() < o.min_seen_fraction || !s.middle_shown || !s.ends_seen)
    return LocationDoubt::kHidden;
  if (m.rmse_m > o.max_fit_rmse_m) return LocationDoubt::kLooseFit;
  return LocationDoubt::kNone;
}

api::ImageGray8 candidate_mask(const TableScene& scene, int width, int height,
                               const ObjectLocalisationOptions& o) {
  check_size(scene, width, height);
  api::ImageGray8 out(width, height, 1, 0);
  for (const auto& r : scene.objects) {
    if (static_cast<int>(r.points) < o.min_region_points) continue;
    for (std::size_t i = 0; i < out.data.size(); ++i) out.data[i] |= r.mask.data[i];
  }
  return out;
}

std::vector<api::ObjectModel> describe_regions(const api::ImageRgb8& image, const TableScene& scene,
                                               const std::vector<Eigen::Vector3d>& palette,
                                               const DescribeOptions& options, int erode_px) {
  std::vector<api::ObjectModel> out(scene.objects.size());
  api::ImageGray8 eroded;
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    const auto& mask = scene.objects[k].mask;
    const bool use_eroded = erode_px > 0 && detail::erode_mask(mask, erode_px, eroded) >= 50;
    try {
      out[k] = describe_region(image, use_eroded ? eroded : mask, palette, options);
    } catch (const PerceptionError& e) {
      if (e.code() != ErrorCode::kEmptyRegion) throw;
    }
  }
  return out;
}

namespace {

// The upright fit of template `template_index` from each of `starts` (see
// fit_template()), none for a start with under 10 points in its crop.
std::vector<std::optional<TemplateMatch>> fits_from(
    const TemplateMatcher& matcher, std::size_t template_index, const ObjectRegion& region,
    const TableScene& scene, const PointCloud& cloud, const api::StereoRig& rig,
    const std::vector<Eigen::Vector3d>& starts, const ObjectLocalisationOptions& o) {
  const auto [top, radius] = template_size(matcher.templates()[template_index]);
  std::vector<Eigen::Vector3d> points, near;
  detail::region_points(cloud, region, std::numeric_limits<std::size_t>::max(), points);
  const double reach = radius + o.crop_margin_m, reach2 = reach * reach;
  // A template point counts as seen only where the depth image could show it.
  const auto seen = detail::observable(rig, cloud, o.crop_margin_m);
  std::vector<std::optional<TemplateMatch>> out;
  for (const Eigen::Vector3d& start : starts) {
    near.clear();
    for (const auto& p : points) {
      if ((p - start).head<2>().squaredNorm() <= reach2 &&
          scene.table.height(p) <= top + o.crop_margin_m)
        near.push_back(p);
    }
    if (near.size() < 10) {
      out.emplace_back();
      continue;
    }
    const std::size_t stride = (near.size() + static_cast<std::size_t>(o.max_template_points) - 1) /
                               static_cast<std::size_t>(o.max_template_points);
    std::size_t kept = 0;
    for (std::size_t i = 0; i < near.size(); i += stride) near[kept++] = near[i];
    near.resize(kept);
    out.emplace_back(
        matcher.match(template_index, near, start, rig.table_from_left.translation(), seen, true));
  }
  return out;
}

}  // namespace

std::optional<TemplateMatch> fit_template(const TemplateMatcher& matcher,
                                          std::size_t template_index, const ObjectRegion& region,
                                          const TableScene& scene, const PointCloud& cloud,
                                          const api::StereoRig& rig,
                                          const std::vector<Eigen::Vector3d>& starts,
                                          const ObjectLocalisationOptions& o) {
  check_fit(matcher, template_index, o);
  check_mask(region.mask, cloud, "region.mask");
  const double radius = template_size(matcher.templates()[template_index]).second;
  std::vector<Eigen::Vector3d> all = starts;
  const auto extent_starts = region_starts(region, scene, radius);
  all.insert(all.end(), extent_starts.begin(), extent_starts.end());
  // A fit counts only when its footprint overlaps the region's extent: fits
  // from different starts see different crops of the region, and a crop
  // of a few points lets the template slide off the object at a low
  // likelihood.
  Eigen::AlignedBox2d on_region(region.extent.min().head<2>(), region.extent.max().head<2>());
  on_region.min().array() -= radius, on_region.max().array() += radius;
  std::optional<TemplateMatch> best;
  bool best_on = false;
  for (const auto& m : fits_from(matcher, template_index, region, scene, cloud, rig, all, o)) {
    if (!m) continue;
    const bool on = on_region.contains(m->table_from_object.translation().head<2>());
    if (!best || (on && !best_on) || (on == best_on && m->likelihood < best->likelihood))
      best = m, best_on = on;
  }
  return best;
}

SettledFit settle_fit(const TemplateMatcher& matcher, std::size_t template_index,
                      const ObjectRegion& region, const TableScene& scene, const PointCloud& cloud,
                      const api::StereoRig& rig, const TemplateMatch& first,
                      const ObjectLocalisationOptions& o) {
  check_fit(matcher, template_index, o);
  check_mask(region.mask, cloud, "region.mask");
  check_doubt_options(o);
  check_slide_options(o);
  const auto& t = matcher.templates()[template_index];
  const double radius = template_size(t).second;
  const FitSupport first_support =
      fit_support(t, first.table_from_object, rig, cloud, o.support_tolerance_m);
  SettledFit out{first, first_support, fit_doubt(first, first_support, o)};
  if (!std::isfinite(o.slide_gain)) return out;
  // A fit may slide along the object, most where the region merges it with
  // a neighbour, to where more of the template is hidden or seen through.
  // Picking the best of five inflates the score, so the first fit's doubt,
  // if any, stays; another search fit as good away from the kept one
  // leaves it ambiguous (the first fit, replaced, scored slide_gain lower).
  const Eigen::Isometry3d& pose = first.table_from_object;
  std::vector<Eigen::Vector3d> starts;
  for (int axis = 0; axis < 2; ++axis) {
    for (const double sign : {-1.0, 1.0}) {
      const Eigen::Vector3d d = pose.linear().col(axis) * (sign * o.slide_start * radius);
      starts.push_back(detail::on_plane(scene.table, (pose.translation() + d).head<2>()));
    }
  }
  double best_score = first_support.balance() + o.slide_gain;
  const double loosest = std::max(o.max_fit_rmse_m, first.rmse_m);
  std::vector<std::pair<Eigen::Vector2d, double>> found;  // each search fit: position, balance
  bool replaced = false;
  for (const auto& f : fits_from(matcher, template_index, region, scene, cloud, rig, starts, o)) {
    if (!f || f->rmse_m > loosest ||
        (f->table_from_object.translation() - pose.translation()).head<2>().norm() > radius)
      continue;
    const auto sf = fit_support(t, f->table_from_object, rig, cloud, o.support_tolerance_m);
    if (2 * sf.facing < first_support.facing) continue;
    found.emplace_back(f->table_from_object.translation().head<2>(), sf.balance());
    if (sf.balance() <= best_score) continue;
    best_score = sf.balance(), replaced = true;
    out.match = *f;
    out.support = sf;
  }
  if (replaced && out.doubt == LocationDoubt::kNone)
    out.doubt = fit_doubt(out.match, out.support, o);
  for (const auto& [at, balance] : found) {
    if (out.doubt == LocationDoubt::kNone && balance >= out.support.balance() &&
        (at - out.match.table_from_object.translation().head<2>()).norm() > o.ambiguity_m) {
      out.doubt = LocationDoubt::kAmbiguous;
    }
  }
  return out;
}

std::vector<TemplateMatch> shape_matches(const TemplateMatcher& matcher, const ObjectRegion& region,
                                         const TableScene& scene, const PointCloud& cloud,
                                         const api::StereoRig& rig,
                                         const ObjectLocalisationOptions& o) {
  check_fit(matcher, 0, o);
  check_mask(region.mask, cloud, "region.mask");
  std::vector<Eigen::Vector3d> points;
  detail::region_points(cloud, region, static_cast<std::size_t>(o.max_template_points), points);
  std::vector<std::vector<Eigen::Vector3d>> starts;
  for (const auto& t : matcher.templates())
    starts.push_back(region_starts(region, scene, template_size(t).second));
  return matcher.match_all(points, starts, rig.table_from_left.translation(),
                           detail::observable(rig, cloud, o.crop_margin_m));
}

std::vector<double> mask_shape_histogram(const TemplateMatcher& matcher,
                                         const api::ImageGray8& mask, const TableScene& scene,
                                         const PointCloud& cloud, const api::StereoRig& rig,
                                         const ObjectLocalisationOptions& o) {
  check_mask(mask, cloud, "mask");
  ObjectRegion r;
  r.mask = api::ImageGray8(mask.width, mask.height, 1, 0);
  for (int v = 0; v < mask.height; ++v) {
    for (int u = 0; u < mask.width; ++u) {
      if (mask.at(u, v) == 0 || !cloud.valid(u, v)) continue;
      const Eigen::Vector3d p = cloud.point(u, v).cast<double>();
      if (scene.table.height(p) < o.min_height_m) continue;
      r.mask.at(u, v) = 255;
      r.extent.extend(p);
      r.pixels.extend(Eigen::Vector2i(u, v));
      ++r.points;
    }
  }
  std::vector<double> h;
  if (r.points < 10) return h;
  for (const auto& m : shape_matches(matcher, r, scene, cloud, rig, o)) h.push_back(m.likelihood);
  return h;
}

ObjectLocation locate_object(const VoteMatrix& votes, const api::ObjectModel& object,
                             const TableScene& scene,
                             const std::vector<api::ObjectModel>& region_models,
                             const PointCloud& cloud, const api::StereoRig& rig,
                             const TemplateMatcher& matcher, std::size_t template_index,
                             const ObjectLocalisationOptions& o) {
  if (votes.votes.empty())
    throw PerceptionError(ErrorCode::kBadOption, "votes", "empty", "the vote matrix has no cell");
  check_fit(matcher, template_index, o);
  if (!(o.vote_tie >= 0 && o.vote_tie < 1))
    throw PerceptionError(ErrorCode::kBadOption, "vote_tie", std::to_string(o.vote_tie),
                          "must be in [0, 1)");
  if (!(o.max_colour_distance >= 0)) {
    throw PerceptionError(ErrorCode::kBadOption, "max_colour_distance",
                          std::to_string(o.max_colour_distance), "must be >= 0");
  }
  if (!(o.floating_colour_distance >= 0)) {
    throw PerceptionError(ErrorCode::kBadOption, "floating_colour_distance",
                          std::to_string(o.floating_colour_distance), "must be >= 0");
  }
  check_doubt_options(o);
  check_slide_options(o);
  if (region_models.size() != scene.objects.size()) {
    throw PerceptionError(ErrorCode::kBadOption, "region_models",
                          std::to_string(region_models.size()),
                          "need one per region (" + std::to_string(scene.objects.size()) + ")");
  }
  check_size(scene, cloud.width(), cloud.height());
  const auto [top, radius] = template_size(matcher.templates()[template_index]);
  const Eigen::Matrix3d h_mid = plane_homography(rig, top / 2);
  auto cell_in = [&](const ObjectRegion& r, int col, int row) {
    const Eigen::Vector2d c = votes.window_centre(col, row);
    const int u = static_cast<int>(std::lround(c.x())), v = static_cast<int>(std::lround(c.y()));
    return u >= 0 && v >= 0 && u < r.mask.width && v < r.mask.height && r.mask.at(u, v) != 0;
  };

  ObjectLocation out;
  // A region can win when its colour model is near the object's and it
  // stands on the table, its foot is hidden, or (a floating region: the
  // hand, or an object whose foot the stereo lost) its colour is nearer still.
  std::vector<double> peak(scene.objects.size(), 0.0),
      colour(scene.objects.size(), std::numeric_limits<double>::infinity());
  double best = 0;
  const auto seen = detail::observable(rig, cloud, o.crop_margin_m);
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    const auto& r = scene.objects[k];
    // An object stands on the table: a region whose lowest point is above
    // the object's top (the arm over the scene, an object stacked on
    // another) is not it, however its foot is hidden.
    if (static_cast<int>(r.points) < o.min_region_points ||
        scene.table.height(r.extent.min()) > top + o.crop_margin_m)
      continue;
    if (!region_models[k].cch.counts.empty() &&
        region_models[k].cch.counts.size() == object.cch.counts.size()) {
      colour[k] = model_distance(region_models[k], object, o.distance);
    }
    if (!(colour[k] <= o.max_colour_distance) ||
        (colour[k] > o.floating_colour_distance && !on_table(r, scene, cloud, seen, o)))
      continue;
    for (int row = 0; row < votes.rows; ++row) {
      for (int col = 0; col < votes.cols; ++col) {
        if (votes.at(col, row) > peak[k] && cell_in(r, col, row)) peak[k] = votes.at(col, row);
      }
    }
    best = std::max(best, peak[k]);
  }
  // Of the regions whose votes tie, one recognised as another object
  // (region_models' labels) loses to one that is not; then the nearest in
  // colour wins.
  auto other = [&](std::size_t k) {
    const auto& l = region_models[k].label;
    return !object.label.empty() && !l.empty() && l != kUnknownLabel && l != object.label;
  };
  std::pair<bool, double> nearest{true, std::numeric_limits<double>::infinity()};
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    if (best <= 0 || peak[k] <= 0 || peak[k] < (1 - o.vote_tie) * best) continue;
    const std::pair<bool, double> key{other(k), colour[k]};
    if (key < nearest || out.region < 0) nearest = key, out.region = static_cast<int>(k);
  }
  if (out.region < 0) {
    out.image = localise(votes, o.grow_fraction);
    out.position = detail::on_plane(scene.table, apply_homography(h_mid, out.image.pixel));
    return out;
  }

  // Votes inside the winning region only, localised there; the region's
  // points near that place fitted by the object's template, started there.
  const auto& region = scene.objects[static_cast<std::size_t>(out.region)];
  VoteMatrix inside = votes;
  for (int row = 0; row < votes.rows; ++row) {
    for (int col = 0; col < votes.cols; ++col) {
      if (!cell_in(region, col, row))
        inside.votes[static_cast<std::size_t>(row) * static_cast<std::size_t>(votes.cols) +
                     static_cast<std::size_t>(col)] = 0;
    }
  }
  out.image = localise(inside, o.grow_fraction);
  const Eigen::Vector3d vote_start =
      detail::on_plane(scene.table, apply_homography(h_mid, out.image.pixel));
  out.position = vote_start;
  auto m = fit_template(matcher, template_index, region, scene, cloud, rig, {vote_start}, o);
  // An object the hand or another object cuts in two is two regions, and
  // a fit of one part may slide along where the other is: the regions that
  // may win and reach into the fitted footprint join the winner's and the
  // template is fitted again over them.
  ObjectRegion joined = region;
  if (m) {
    bool any = false;
    for (std::size_t k = 0; k < scene.objects.size(); ++k) {
      const auto& r = scene.objects[k];
      if (static_cast<int>(k) == out.region || peak[k] <= 0) continue;
      const Eigen::AlignedBox2d box(r.extent.min().head<2>(), r.extent.max().head<2>());
      if (box.exteriorDistance(m->table_from_object.translation().head<2>()) > radius) continue;
      for (std::size_t i = 0; i < joined.mask.data.size(); ++i)
        joined.mask.data[i] |= r.mask.data[i];
      joined.extent.extend(r.extent);
      joined.pixels.extend(r.pixels);
      joined.points += r.points;
      any = true;
    }
    if (any) {
      if (auto again = fit_template(matcher, template_index, joined, scene, cloud, rig,
                                    {vote_start, m->table_from_object.translation()}, o))
        m = again;
    }
  }
  if (m) {
    const auto settled = settle_fit(matcher, template_index, joined, scene, cloud, rig, *m, o);
    out.source = LocationSource::kRegionTemplate;
    m = settled.match;
    out.support = settled.support;
    out.doubt = settled.doubt;
    out.position = m->table_from_object.translation();
    const Eigen::Matrix3d rot = m->table_from_object.linear();
    out.yaw = std::atan2(rot(1, 0), rot(0, 0));
    // The winning region recognised as another object: on validation seeds
    // 7213 and 7295 a cup in the hand took a bottle's and a soda can's
    // regions, within max_colour_distance and without a tie.
    const std::size_t w = static_cast<std::size_t>(out.region);
    if (out.doubt == LocationDoubt::kNone && other(w)) out.doubt = LocationDoubt::kOtherObject;
    // Another region whose votes and colour come as close lies away from
    // the fit: the colour model cannot tell which is the object (even when
    // recognition names that region another object: on validation seed
    // 7044 a cup's region was named so). So does a region much nearer in
    // colour whose votes come near, unless named another object (an
    // object lifted by the hand or mostly hidden, whose small region of its
    // very colour lost the votes to a merged region of a near colour).
    for (std::size_t k = 0; k < scene.objects.size() && out.doubt == LocationDoubt::kNone; ++k) {
      if (k == w || peak[k] <= 0) continue;
      const bool as_near = peak[k] >= (1 - o.rival_vote_tie) * peak[w] &&
                           colour[k] <= colour[w] + o.rival_colour_tie;
      const bool nearer = !other(k) && peak[k] >= (1 - o.rival_near_vote_tie) * peak[w] &&
                          colour[k] < o.rival_colour_ratio * colour[w];
      if (!as_near && !nearer) continue;
      const Eigen::AlignedBox2d box(scene.objects[k].extent.min().head<2>(),
                                    scene.objects[k].extent.max().head<2>());
      if (box.exteriorDistance(out.position.head<2>()) > radius) out.doubt = LocationDoubt::kRival;
    }
  }
  return out;
}

}  // namespace pbd::perception
