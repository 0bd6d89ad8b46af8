#include "objects_eval.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "pbd/perception/attention/attention.hpp"
#include "pbd/perception/objects/object_localisation.hpp"
#include "pbd/perception/objects/object_recognition.hpp"
#include "pbd/perception/objects/pictures.hpp"
#include "pbd/perception/scene/evaluation.hpp"
#include "pbd/perception/scene/pipeline.hpp"
#include "pbd/perception/stereo/calibration.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::eval {
namespace {

using FrameOrError = api::Result<perception::FrameResult, perception::FrameError>;

struct View {
  std::size_t model = 0;  // catalogue index
  std::uint16_t id = 0;   // label in the frame
  api::ObjectModel features;
};

// Visible objects of a frame with at least min_pixels pixels.
std::vector<std::pair<std::size_t, std::uint16_t>> visible(const sim::Scene& scene,
                                                           const sim::StereoFrame& f,
                                                           int min_pixels) {
  std::vector<std::pair<std::size_t, std::uint16_t>> out;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const auto id = static_cast<std::uint16_t>(sim::kFirstObjectId + i);
    const auto n = std::count(f.ids.data.begin(), f.ids.data.end(), id);
    if (n >= min_pixels) out.emplace_back(scene.objects[i].model, id);
  }
  return out;
}

const char* doubt_name(perception::LocationDoubt d) {
  switch (d) {
    case perception::LocationDoubt::kNone:
      return "sure";
    case perception::LocationDoubt::kNoRegion:
      return "in doubt: no template fit";
    case perception::LocationDoubt::kHidden:
      return "in doubt: template mostly hidden";
    case perception::LocationDoubt::kContradicted:
      return "in doubt: template seen through";
    case perception::LocationDoubt::kLooseFit:
      return "in doubt: loose fit";
    case perception::LocationDoubt::kRival:
      return "in doubt: a rival region";
    case perception::LocationDoubt::kAmbiguous:
      return "in doubt: ambiguous fit";
    case perception::LocationDoubt::kOtherObject:
      return "in doubt: region recognised as another object";
  }
  return "?";
}

}  // namespace

std::vector<double> quantiles(std::vector<double> v) {
  if (v.empty()) return {0, 0, 0};
  std::sort(v.begin(), v.end());
  auto q = [&](double p) {
    return v[std::min(v.size() - 1,
                      static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5))];
  };
  return {q(0.5), q(0.9), v.back()};
}

ObjectEvalResult evaluate_objects(const ObjectEvalOptions& o) {
  if (!o.pictures_dir.empty()) std::filesystem::create_directories(o.pictures_dir);
  const auto rig = sim::head_stereo_rig(o.width, o.height);
  const auto cat = api::load_object_catalog(api::default_object_catalog_path());
  const sim::StereoRenderer renderer(rig, cat);
  ObjectEvalResult res;

  // Training: frames, their object masks, the palette over object pixels, one model per label.
  std::vector<sim::StereoFrame> train;
  std::vector<sim::Scene> train_scenes;
  sim::SceneSamplerOptions train_sampler;
  train_sampler.occluder_probability = 0;
  for (int i = 0; i < o.train_scenes; ++i) {
    const std::uint64_t seed = o.train_first_seed + static_cast<std::uint64_t>(i);
    train_scenes.push_back(sim::sample_scene(cat, seed, train_sampler));
    train.push_back(renderer.render(train_scenes.back(), seed));
  }
  std::vector<api::ImageGray8> object_masks(train.size());
  std::vector<const api::ImageRgb8*> ims;
  std::vector<const api::ImageGray8*> masks;
  for (std::size_t k = 0; k < train.size(); ++k) {
    object_masks[k] = api::ImageGray8(o.width, o.height, 1, 0);
    for (std::size_t p = 0; p < train[k].ids.data.size(); ++p)
      object_masks[k].data[p] = train[k].ids.data[p] >= sim::kFirstObjectId ? 255 : 0;
    ims.push_back(&train[k].left);
    masks.push_back(&object_masks[k]);
  }
  const auto palette = perception::kmeans_palette(ims, masks, o.colours, o.train_first_seed);
  // Shape histograms as the attention analysis takes them: its depth, table and template settings.
  const perception::AttentionOptions attention;
  perception::PipelineOptions popt;
  popt.depth = attention.depth;
  popt.table = attention.table;
  popt.update_map = false;
  perception::StereoPipeline pipeline(rig, popt);
  const perception::TemplateMatcher shape_matcher(cat.objects, attention.templates);
  perception::ObjectLocalisationOptions shape_fit;
  shape_fit.max_template_points = attention.max_template_points;
  shape_fit.min_height_m = attention.table.min_height_m;
  std::vector<std::string> names;
  for (const auto& t : cat.objects) names.push_back(t.name);
  // The view's colour model and, with o.shape, its shape histogram on the frame's stereo depth
  // under its mask.
  auto describe = [&](const api::ImageRgb8& left, const api::ImageGray8& mask,
                      const FrameOrError& frame) {
    auto m = perception::describe_region(left, mask, palette);
    if (o.shape && frame.has_value()) {
      m.shape_histogram = perception::mask_shape_histogram(shape_matcher, mask, frame.value().scene,
                                                           frame.value().cloud, rig, shape_fit);
      if (!m.shape_histogram.empty()) m.shape_templates = names;
    }
    return m;
  };
  std::vector<View> train_views;
  for (std::size_t k = 0; k < train.size(); ++k) {
    const auto frame = pipeline.process(train[k].left, train[k].right);
    for (const auto& [model, id] : visible(train_scenes[k], train[k], o.min_pixels)) {
      View v{model, id, describe(train[k].left, perception::label_mask(train[k].ids, id), frame)};
      v.features.label = cat.objects[model].name;
      train_views.push_back(std::move(v));
    }
  }
  res.train_views = static_cast<int>(train_views.size());
  auto build = [&](const std::string& leave_out) {
    perception::ObjectRecogniser r(o.distance);
    for (const auto& v : train_views) {
      if (v.features.label != leave_out) r.add_view(v.features);
    }
    return r;
  };
  perception::ObjectRecogniser rec = build("");
  // "Unknown" threshold: unknown_factor x the largest distance of a training view to its own model.
  double own_max = 0;
  for (const auto& v : train_views) {
    for (const auto& m : rec.models()) {
      if (m.label == v.features.label)
        own_max = std::max(own_max, perception::model_distance(v.features, m, rec.options()));
    }
  }
  perception::RecognitionOptions ropt = rec.options();
  ropt.max_distance = o.unknown_factor * own_max;
  ropt.min_margin = o.min_margin;
  res.max_distance = ropt.max_distance;
  rec.set_options(ropt);
  std::vector<perception::ObjectRecogniser> leave_one_out;
  for (const auto& t : cat.objects) {
    leave_one_out.push_back(build(t.name));
    leave_one_out.back().set_options(ropt);
  }

  // Held-out scenes.
  sim::SceneSamplerOptions test_sampler;
  test_sampler.occluder_probability = o.occluder_probability;
  perception::CchScanner scanner(palette, 10.0, o.scan);
  perception::ObjectLocalisationOptions localisation = o.localisation;
  localisation.distance = ropt;

  perception::VoteMatrix votes;
  double localise_s = 0;
  const perception::TemplateMatcher& matcher = shape_matcher;
  for (int i = 0; i < o.test_scenes; ++i) {
    const std::uint64_t seed = o.test_first_seed + static_cast<std::uint64_t>(i);
    const auto scene = sim::sample_scene(cat, seed, test_sampler);
    const auto f = renderer.render(scene, seed);
    const auto frame = pipeline.process(f.left, f.right);
    auto region_models = frame.has_value()
                             ? perception::describe_regions(f.left, frame.value().scene, palette)
                             : std::vector<api::ObjectModel>{};
    const auto candidates =
        frame.has_value()
            ? perception::candidate_mask(frame.value().scene, o.width, o.height, o.localisation)
            : api::ImageGray8{};
    // Each region recognised (shape + hue + CCH): locate_object() does not
    // let a region recognised as another object win a tie of votes.
    if (frame.has_value() && (o.region_localisation || o.stereo_regions)) {
      const auto& regions = frame.value().scene.objects;
      for (std::size_t r = 0; r < regions.size(); ++r) {
        const auto& region = regions[r];
        std::string label = perception::kUnknownLabel;
        try {
          auto m = perception::describe_region(f.left, region.mask, palette);
          if (o.shape && region.points >= 10) {
            for (const auto& t :
                 perception::shape_matches(shape_matcher, region, frame.value().scene,
                                           frame.value().cloud, rig, shape_fit)) {
              m.shape_histogram.push_back(t.likelihood);
            }
            m.shape_templates = names;
          }
          label = rec.recognise(m).label;
        } catch (const perception::PerceptionError&) {
          // (a region with no pixel pair: unknown)
        }
        region_models[r].label = label;
        if (!o.stereo_regions) continue;
        double best = 0;
        std::size_t best_model = 0;
        for (std::size_t k = 0; k < scene.objects.size(); ++k) {
          const double iou = perception::mask_iou(
              region.mask,
              perception::label_mask(f.ids, static_cast<std::uint16_t>(sim::kFirstObjectId + k)));
          if (iou > best) best = iou, best_model = scene.objects[k].model;
        }
        if (best < o.min_iou) {
          ++res.region_unmatched;
          if (label != perception::kUnknownLabel) ++res.region_unmatched_labelled;
          continue;
        }
        ++res.region_views;
        if (label == cat.objects[best_model].name)
          ++res.region_correct;
        else if (label == perception::kUnknownLabel)
          ++res.region_unknown;
        else
          ++res.region_wrong;
      }
    }
    for (const auto& [model, id] : visible(scene, f, o.min_pixels)) {
      const auto& name = cat.objects[model].name;
      const auto features = describe(f.left, perception::label_mask(f.ids, id), frame);
      const auto r = rec.recognise(features);
      if (r.label != name && o.print_failures) {
        std::printf(
            "  view %d (seed %llu): %s recognised as %s (nearest %s %.3g, then %s %.3g; limit "
            "%.3g)\n",
            res.test_views, static_cast<unsigned long long>(seed), name.c_str(), r.label.c_str(),
            r.ranked[0].label.c_str(), r.ranked[0].distance, r.ranked[1].label.c_str(),
            r.ranked[1].distance, ropt.max_distance);
      }
      ++res.test_views;
      if (r.label == name)
        ++res.correct;
      else if (r.label == perception::kUnknownLabel)
        ++res.unknown;
      else
        ++res.wrong;
      ++res.novel_views;
      if (leave_one_out[model].recognise(features).label != perception::kUnknownLabel)
        ++res.novel_wrong;
      // Localisation of the true object's model: the whole image (the baseline) and the stereo
      // regions.
      const auto t0 = std::chrono::steady_clock::now();
      scanner.set_image(f.left);
      const auto it = std::find_if(rec.models().begin(), rec.models().end(),
                                   [&](const api::ObjectModel& m) { return m.label == name; });
      if (it == rec.models().end()) continue;
      perception::ScanOptions window = o.scan;
      if (o.object_windows) {
        const int side = std::clamp(static_cast<int>(o.window_fraction * rig.left.fx * 2 *
                                                     cat.objects[model].footprint_radius() / 0.75),
                                    8, 80);
        window = perception::ScanOptions{side, side, o.scan.step};
      }
      const auto whole = perception::localise_over_scales(scanner, it->cch, window, o.window_scales,
                                                          o.grow_fraction, votes);
      const double mid_height = cat.objects[model].bounds().max().z() / 2;
      const Eigen::Matrix3d h_mid = perception::plane_homography(rig, mid_height);
      perception::Localisation loc = whole;
      Eigen::Vector2d est = perception::apply_homography(h_mid, whole.pixel);
      perception::LocationDoubt doubt = perception::LocationDoubt::kNoRegion;
      perception::FitSupport support;
      if (o.region_localisation && frame.has_value()) {
        scanner.set_image(f.left, &candidates);
        scanner.set_scan(window);  // the object's window, whatever size won the whole image
        scanner.votes(it->cch, votes);
        const auto at =
            perception::locate_object(votes, *it, frame.value().scene, region_models,
                                      frame.value().cloud, rig, matcher, model, localisation);
        loc = at.image;
        est = at.position.head<2>();
        doubt = at.doubt;
        support = at.support;
        ++(at.source == perception::LocationSource::kRegionTemplate ? res.from_region
                                                                    : res.from_image);
      } else {
        ++res.from_image;
      }
      localise_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const Eigen::Vector2d truth =
          f.objects[id - sim::kFirstObjectId].table_from_object.translation().head<2>();
      res.localisation_error_mm.push_back(1000 * (est - truth).norm());
      res.localisation_sure.push_back(doubt == perception::LocationDoubt::kNone);
      ++res.doubts[static_cast<std::size_t>(doubt)];
      if (o.print_failures &&
          (res.localisation_error_mm.back() > 20 || doubt != perception::LocationDoubt::kNone)) {
        std::printf(
            "  view %d (seed %llu): %s placed %.1f mm off (at %.3f, %.3f; truth %.3f, %.3f) from "
            "%s, %s (template seen %.2f, "
            "seen through %.2f of %d samples)\n",
            res.test_views, static_cast<unsigned long long>(seed), name.c_str(),
            res.localisation_error_mm.back(), est.x(), est.y(), truth.x(), truth.y(),
            o.region_localisation && frame.has_value() ? "a stereo region"
                                                       : "the whole image's votes",
            doubt_name(doubt), support.seen_fraction(), support.through_fraction(), support.facing);
      }
      res.image_localisation_error_mm.push_back(
          1000 * (perception::apply_homography(h_mid, whole.pixel) - truth).norm());
      // Eq. 4 itself: the image of the true mid-height centre maps back
      // exactly; the true mask's pixel centroid (what a perfect vote
      // localisation would give) does not, by the visible side's offset.
      const Eigen::Vector3d centre(truth.x(), truth.y(), mid_height);
      const Eigen::Vector2d centre_px = rig.left.project(rig.table_from_left.inverse() * centre);
      res.homography_error_mm.push_back(
          1000 * (perception::apply_homography(h_mid, centre_px) - truth).norm());
      const auto mask = perception::label_mask(f.ids, id);
      Eigen::Vector2d mask_px = Eigen::Vector2d::Zero();
      double n = 0;
      for (int v = 0; v < mask.height; ++v) {
        for (int u = 0; u < mask.width; ++u) {
          if (mask.at(u, v)) mask_px += Eigen::Vector2d(u, v), n += 1;
        }
      }
      res.mask_centroid_error_mm.push_back(
          1000 * (perception::apply_homography(h_mid, mask_px / n) - truth).norm());
      if (!o.pictures_dir.empty() &&
          static_cast<int>(res.localisation_error_mm.size()) <= o.pictures) {
        const std::string stem = o.pictures_dir + "/view" +
                                 std::to_string(res.localisation_error_mm.size()) + "_" + name;
        perception::write_image(perception::mask_picture(f.left, mask), stem + "_mask.png");
        perception::write_image(
            perception::vote_matrix_picture(votes, o.width, o.height, &loc.pixel),
            stem + "_votes.png");
        perception::write_image(perception::hue_histogram_picture(features.hue_histogram),
                                stem + "_hue.png");
        perception::write_image(perception::cch_picture(features.cch), stem + "_cch.png");
      }
    }
  }
  if (!res.localisation_error_mm.empty())
    res.localise_ms = 1000 * localise_s / static_cast<double>(res.localisation_error_mm.size());
  return res;
}

int eval_objects(const ObjectEvalOptions& o) {
  const auto r = evaluate_objects(o);
  std::printf(
      "objects: %d training views (seeds %llu-%llu, no hand), %d held-out views (seeds %llu-%llu, "
      "hand over %.0f %% of scenes), %dx%d\n",
      r.train_views, static_cast<unsigned long long>(o.train_first_seed),
      static_cast<unsigned long long>(o.train_first_seed +
                                      static_cast<std::uint64_t>(o.train_scenes) - 1),
      r.test_views, static_cast<unsigned long long>(o.test_first_seed),
      static_cast<unsigned long long>(o.test_first_seed +
                                      static_cast<std::uint64_t>(o.test_scenes) - 1),
      100 * o.occluder_probability, o.width, o.height);
  std::printf(
      "  recognition (%s, %d colours): correct %d, wrong %d (error %.2f %%, goal <= 2 %%), unknown "
      "%d (%.2f %%); threshold %.3g\n",
      o.shape ? "shape + hue + CCH" : "hue + CCH", o.colours, r.correct, r.wrong,
      100 * r.error_rate(), r.unknown, 100 * r.unknown_rate(), r.max_distance);
  std::printf(
      "  leave-one-label-out: %d of %d views of an unstored label got a label (%.1f %%), the rest "
      "\"unknown\"\n",
      r.novel_wrong, r.novel_views, r.novel_views ? 100.0 * r.novel_wrong / r.novel_views : 0.0);
  auto line = [](const char* what, const std::vector<double>& e) {
    const auto q = quantiles(e);
    std::printf(
        "  %s: median %.1f mm, p90 %.1f mm, max %.1f mm; within 10 mm %.1f %%, within 20 mm %.1f "
        "%%, within 50 mm %.1f %%\n",
        what, q[0], q[1], q[2], 100 * ObjectEvalResult::fraction_within(e, 10),
        100 * ObjectEvalResult::fraction_within(e, 20),
        100 * ObjectEvalResult::fraction_within(e, 50));
  };
  line(o.region_localisation ? "localisation (CCH votes in the stereo regions, template matching)"
                             : "localisation (CCH votes, eq. 4 at mid-height)",
       r.localisation_error_mm);
  std::printf(
      "    %d views placed from a stereo region, %d from the whole image's votes; %.2f ms per view "
      "(votes + localisation, "
      "stereo not counted)\n",
      r.from_region, r.from_image, r.localise_ms);
  const auto sure = r.errors_where(true), unsure = r.errors_where(false);
  line("  of them sure (ObjectLocation::sure())", sure);
  std::printf(
      "    %zu of %zu views in doubt (%.1f %%; %zu of them within 20 mm): %d no template fit, %d "
      "template mostly hidden, "
      "%d seen through, %d loose fit, %d a rival region, %d ambiguous, %d another object's region; "
      "%zu sure views over 20 mm off\n",
      unsure.size(), r.localisation_error_mm.size(),
      r.localisation_error_mm.empty() ? 0.0
                                      : 100.0 * static_cast<double>(unsure.size()) /
                                            static_cast<double>(r.localisation_error_mm.size()),
      static_cast<std::size_t>(
          std::count_if(unsure.begin(), unsure.end(), [](double e) { return e <= 20; })),
      r.doubts[static_cast<std::size_t>(perception::LocationDoubt::kNoRegion)],
      r.doubts[static_cast<std::size_t>(perception::LocationDoubt::kHidden)],
      r.doubts[static_cast<std::size_t>(perception::LocationDoubt::kContradicted)],
      r.doubts[static_cast<std::size_t>(perception::LocationDoubt::kLooseFit)],
      r.doubts[static_cast<std::size_t>(perception::LocationDoubt::kRival)],
      r.doubts[static_cast<std::size_t>(perception::LocationDoubt::kAmbiguous)],
      r.doubts[static_cast<std::size_t>(perception::LocationDoubt::kOtherObject)],
      static_cast<std::size_t>(
          std::count_if(sure.begin(), sure.end(), [](double e) { return e > 20; })));
  line("baseline: whole-image CCH votes, eq. 4 at mid-height", r.image_localisation_error_mm);
  line("eq. 4 check: true centre's image through eq. 4", r.homography_error_mm);
  line("eq. 4 check: true mask's pixel centroid through eq. 4", r.mask_centroid_error_mm);
  if (o.stereo_regions) {
    std::printf(
        "  stereo regions (depth + table segmentation): %d matched to an object (IoU >= %.2f): "
        "correct %d, wrong %d (%.2f %%), "
        "unknown %d; %d unmatched regions, %d of them labelled\n",
        r.region_views, o.min_iou, r.region_correct, r.region_wrong,
        r.region_views ? 100.0 * r.region_wrong / r.region_views : 0.0, r.region_unknown,
        r.region_unmatched, r.region_unmatched_labelled);
  }
  return 0;
}

}  // namespace pbd::eval
