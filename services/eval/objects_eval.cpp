#include "objects_eval.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>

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

/// What evaluation renders with and perceives through, training and
/// held-out scenes alike.
struct Setup {
  explicit Setup(const ObjectEvalOptions& options)
      : o(options),
        rig(sim::head_stereo_rig(o.width, o.height)),
        cat(api::load_object_catalog(api::default_object_catalog_path())),
        renderer(rig, cat),
        pipeline(rig, pipeline_options(attention)),
        shape_matcher(cat.objects, attention.templates) {
    shape_fit.max_template_points = attention.max_template_points;
    shape_fit.min_height_m = attention.table.min_height_m;
    for (const auto& t : cat.objects) names.push_back(t.name);
  }

  // Shape histograms as the attention analysis takes them: its depth, table and template settings.
  static perception::PipelineOptions pipeline_options(const perception::AttentionOptions& a) {
    perception::PipelineOptions popt;
    popt.depth = a.depth;
    popt.table = a.table;
    popt.update_map = false;
    return popt;
  }

  // The view's colour model and, with o.shape, its shape histogram on the frame's stereo depth
  // under its mask.
  [[nodiscard]] api::ObjectModel describe(const std::vector<Eigen::Vector3d>& palette,
                                          const api::ImageRgb8& left, const api::ImageGray8& mask,
                                          const FrameOrError& frame) const {
    auto m = perception::describe_region(left, mask, palette);
    if (o.shape && frame.has_value()) {
      m.shape_histogram = perception::mask_shape_histogram(shape_matcher, mask, frame.value().scene,
                                                           frame.value().cloud, rig, shape_fit);
      if (!m.shape_histogram.empty()) m.shape_templates = names;
    }
    return m;
  }

  const ObjectEvalOptions& o;
  const api::StereoRig rig;
  const api::ObjectCatalog cat;
  const sim::StereoRenderer renderer;
  const perception::AttentionOptions attention;
  perception::StereoPipeline pipeline;
  const perception::TemplateMatcher shape_matcher;
  perception::ObjectLocalisationOptions shape_fit;
  std::vector<std::string> names;
};

/// What training gives: the palette, the recogniser with its calibrated
/// "unknown" threshold, and one recogniser per left-out label.
struct Trained {
  std::vector<Eigen::Vector3d> palette;
  perception::ObjectRecogniser rec;
  perception::RecognitionOptions ropt;
  std::vector<perception::ObjectRecogniser> leave_one_out;
};

// Training: frames, their object masks, the palette over object pixels, one view per visible
// object.
std::vector<View> training_views(Setup& s, std::vector<Eigen::Vector3d>& palette) {
  const auto& o = s.o;
  std::vector<sim::StereoFrame> train;
  std::vector<sim::Scene> train_scenes;
  sim::SceneSamplerOptions train_sampler;
  train_sampler.occluder_probability = 0;
  for (int i = 0; i < o.train_scenes; ++i) {
    const std::uint64_t seed = o.train_first_seed + static_cast<std::uint64_t>(i);
    train_scenes.push_back(sim::sample_scene(s.cat, seed, train_sampler));
    train.push_back(s.renderer.render(train_scenes.back(), seed));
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
  palette = perception::kmeans_palette(ims, masks, o.colours, o.train_first_seed);
  std::vector<View> train_views;
  for (std::size_t k = 0; k < train.size(); ++k) {
    const auto frame = s.pipeline.process(train[k].left, train[k].right);
    for (const auto& [model, id] : visible(train_scenes[k], train[k], o.min_pixels)) {
      View v{model, id,
             s.describe(palette, train[k].left, perception::label_mask(train[k].ids, id), frame)};
      v.features.label = s.cat.objects[model].name;
      train_views.push_back(std::move(v));
    }
  }
  return train_views;
}

Trained train(Setup& s, ObjectEvalResult& res) {
  const auto& o = s.o;
  std::vector<Eigen::Vector3d> palette;
  const std::vector<View> train_views = training_views(s, palette);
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
  for (const auto& t : s.cat.objects) {
    leave_one_out.push_back(build(t.name));
    leave_one_out.back().set_options(ropt);
  }
  return {std::move(palette), std::move(rec), ropt, std::move(leave_one_out)};
}

/// Where one held-out view was placed, and how.
struct Placement {
  perception::Localisation whole;  ///< the whole image's votes (the baseline)
  perception::Localisation loc;    ///< the one used: a region's or the whole image's
  Eigen::Vector2d est;             ///< table position, m
  perception::LocationDoubt doubt = perception::LocationDoubt::kNoRegion;
  perception::FitSupport support;
  Eigen::Matrix3d h_mid;  ///< eq. 4 at the object's mid-height
  double mid_height = 0;
};

/// The held-out scenes: what each adds to the result.
class HeldOut {
 public:
  HeldOut(Setup& s, Trained& t, ObjectEvalResult& res)
      : s_(s), o_(s.o), t_(t), res_(res), scanner_(t.palette, 10.0, o_.scan) {
    test_sampler_.occluder_probability = o_.occluder_probability;
    localisation_ = o_.localisation;
    localisation_.distance = t.ropt;
  }

  void add_scene(std::uint64_t seed);
  /// Time of set_image + votes + localise per view, s, summed.
  [[nodiscard]] double localise_s() const { return localise_s_; }

 private:
  void recognise_regions(const sim::Scene& scene, const sim::StereoFrame& f,
                         const FrameOrError& frame, std::vector<api::ObjectModel>& region_models);
  void count_region(const sim::Scene& scene, const sim::StereoFrame& f, const api::ImageGray8& mask,
                    const std::string& label);
  void add_view(std::uint64_t seed, const sim::StereoFrame& f, const FrameOrError& frame,
                const std::vector<api::ObjectModel>& region_models,
                const api::ImageGray8& candidates, std::size_t model, std::uint16_t id);
  std::optional<Placement> place(const sim::StereoFrame& f, const FrameOrError& frame,
                                 const std::vector<api::ObjectModel>& region_models,
                                 const api::ImageGray8& candidates, std::size_t model);
  void add_eq4_checks(const sim::StereoFrame& f, std::uint16_t id, const Placement& at,
                      const Eigen::Vector2d& truth);
  void write_pictures(const sim::StereoFrame& f, const api::ImageGray8& mask,
                      const std::string& name, const api::ObjectModel& features,
                      const Placement& at);

  Setup& s_;
  const ObjectEvalOptions& o_;
  Trained& t_;
  ObjectEvalResult& res_;
  sim::SceneSamplerOptions test_sampler_;
  perception::CchScanner scanner_;
  perception::ObjectLocalisationOptions localisation_;
  perception::VoteMatrix votes_;
  double localise_s_ = 0;
};

void HeldOut::add_scene(std::uint64_t seed) {
  const auto scene = sim::sample_scene(s_.cat, seed, test_sampler_);
  const auto f = s_.renderer.render(scene, seed);
  const auto frame = s_.pipeline.process(f.left, f.right);
  auto region_models = frame.has_value()
                           ? perception::describe_regions(f.left, frame.value().scene, t_.palette)
                           : std::vector<api::ObjectModel>{};
  const auto candidates =
      frame.has_value()
          ? perception::candidate_mask(frame.value().scene, o_.width, o_.height, o_.localisation)
          : api::ImageGray8{};
  if (frame.has_value() && (o_.region_localisation || o_.stereo_regions))
    recognise_regions(scene, f, frame, region_models);
  for (const auto& [model, id] : visible(scene, f, o_.min_pixels))
    add_view(seed, f, frame, region_models, candidates, model, id);
}

// Each region recognised (shape + hue + CCH): locate_object() does not
// let a region recognised as another object win a tie of votes.
void HeldOut::recognise_regions(const sim::Scene& scene, const sim::StereoFrame& f,
                                const FrameOrError& frame,
                                std::vector<api::ObjectModel>& region_models) {
  const auto& regions = frame.value().scene.objects;
  for (std::size_t r = 0; r < regions.size(); ++r) {
    const auto& region = regions[r];
    std::string label = perception::kUnknownLabel;
    try {
      auto m = perception::describe_region(f.left, region.mask, t_.palette);
      if (o_.shape && region.points >= 10) {
        for (const auto& t :
             perception::shape_matches(s_.shape_matcher, region, frame.value().scene,
                                       frame.value().cloud, s_.rig, s_.shape_fit)) {
          m.shape_histogram.push_back(t.likelihood);
        }
        m.shape_templates = s_.names;
      }
      label = t_.rec.recognise(m).label;
    } catch (const perception::PerceptionError&) {
      // (a region with no pixel pair: unknown)
    }
    region_models[r].label = label;
    if (o_.stereo_regions) count_region(scene, f, region.mask, label);
  }
}

// A stereo region against the true object its mask overlaps best.
void HeldOut::count_region(const sim::Scene& scene, const sim::StereoFrame& f,
                           const api::ImageGray8& mask, const std::string& label) {
  double best = 0;
  std::size_t best_model = 0;
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    const double iou = perception::mask_iou(
        mask, perception::label_mask(f.ids, static_cast<std::uint16_t>(sim::kFirstObjectId + k)));
    if (iou > best) best = iou, best_model = scene.objects[k].model;
  }
  if (best < o_.min_iou) {
    ++res_.region_unmatched;
    if (label != perception::kUnknownLabel) ++res_.region_unmatched_labelled;
    return;
  }
  ++res_.region_views;
  if (label == s_.cat.objects[best_model].name)
    ++res_.region_correct;
  else if (label == perception::kUnknownLabel)
    ++res_.region_unknown;
  else
    ++res_.region_wrong;
}

// Localisation of the true object's model: the whole image (the baseline) and the stereo
// regions. Nullopt when no model has the object's label.
std::optional<Placement> HeldOut::place(const sim::StereoFrame& f, const FrameOrError& frame,
                                        const std::vector<api::ObjectModel>& region_models,
                                        const api::ImageGray8& candidates, std::size_t model) {
  const auto& name = s_.cat.objects[model].name;
  const auto& models = t_.rec.models();
  scanner_.set_image(f.left);
  const auto it = std::find_if(models.begin(), models.end(),
                               [&](const api::ObjectModel& m) { return m.label == name; });
  if (it == models.end()) return std::nullopt;
  perception::ScanOptions window = o_.scan;
  if (o_.object_windows) {
    const int side = std::clamp(static_cast<int>(o_.window_fraction * s_.rig.left.fx * 2 *
                                                 s_.cat.objects[model].footprint_radius() / 0.75),
                                8, 80);
    window = perception::ScanOptions{side, side, o_.scan.step};
  }
  Placement at;
  at.whole = perception::localise_over_scales(scanner_, it->cch, window, o_.window_scales,
                                              o_.grow_fraction, votes_);
  at.mid_height = s_.cat.objects[model].bounds().max().z() / 2;
  at.h_mid = perception::plane_homography(s_.rig, at.mid_height);
  at.loc = at.whole;
  at.est = perception::apply_homography(at.h_mid, at.whole.pixel);
  if (o_.region_localisation && frame.has_value()) {
    scanner_.set_image(f.left, &candidates);
    scanner_.set_scan(window);  // the object's window, whatever size won the whole image
    scanner_.votes(it->cch, votes_);
    const auto located = perception::locate_object(votes_, *it, frame.value().scene, region_models,
                                                   frame.value().cloud, s_.rig, s_.shape_matcher,
                                                   model, localisation_);
    at.loc = located.image;
    at.est = located.position.head<2>();
    at.doubt = located.doubt;
    at.support = located.support;
    ++(located.source == perception::LocationSource::kRegionTemplate ? res_.from_region
                                                                     : res_.from_image);
  } else {
    ++res_.from_image;
  }
  return at;
}

void HeldOut::add_view(std::uint64_t seed, const sim::StereoFrame& f, const FrameOrError& frame,
                       const std::vector<api::ObjectModel>& region_models,
                       const api::ImageGray8& candidates, std::size_t model, std::uint16_t id) {
  const auto& name = s_.cat.objects[model].name;
  const auto features = s_.describe(t_.palette, f.left, perception::label_mask(f.ids, id), frame);
  const auto r = t_.rec.recognise(features);
  if (r.label != name && o_.print_failures) {
    std::printf(
        "  view %d (seed %llu): %s recognised as %s (nearest %s %.3g, then %s %.3g; limit "
        "%.3g)\n",
        res_.test_views, static_cast<unsigned long long>(seed), name.c_str(), r.label.c_str(),
        r.ranked[0].label.c_str(), r.ranked[0].distance, r.ranked[1].label.c_str(),
        r.ranked[1].distance, t_.ropt.max_distance);
  }
  ++res_.test_views;
  if (r.label == name)
    ++res_.correct;
  else if (r.label == perception::kUnknownLabel)
    ++res_.unknown;
  else
    ++res_.wrong;
  ++res_.novel_views;
  if (t_.leave_one_out[model].recognise(features).label != perception::kUnknownLabel)
    ++res_.novel_wrong;
  const auto t0 = std::chrono::steady_clock::now();
  const auto at = place(f, frame, region_models, candidates, model);
  if (!at) return;
  localise_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Eigen::Vector2d truth =
      f.objects[id - sim::kFirstObjectId].table_from_object.translation().head<2>();
  res_.localisation_error_mm.push_back(1000 * (at->est - truth).norm());
  res_.localisation_sure.push_back(at->doubt == perception::LocationDoubt::kNone);
  ++res_.doubts[static_cast<std::size_t>(at->doubt)];
  if (o_.print_failures &&
      (res_.localisation_error_mm.back() > 20 || at->doubt != perception::LocationDoubt::kNone)) {
    std::printf(
        "  view %d (seed %llu): %s placed %.1f mm off (at %.3f, %.3f; truth %.3f, %.3f) from "
        "%s, %s (template seen %.2f, "
        "seen through %.2f of %d samples)\n",
        res_.test_views, static_cast<unsigned long long>(seed), name.c_str(),
        res_.localisation_error_mm.back(), at->est.x(), at->est.y(), truth.x(), truth.y(),
        o_.region_localisation && frame.has_value() ? "a stereo region" : "the whole image's votes",
        doubt_name(at->doubt), at->support.seen_fraction(), at->support.through_fraction(),
        at->support.facing);
  }
  add_eq4_checks(f, id, *at, truth);
  if (!o_.pictures_dir.empty() &&
      static_cast<int>(res_.localisation_error_mm.size()) <= o_.pictures) {
    write_pictures(f, perception::label_mask(f.ids, id), name, features, *at);
  }
}

// The baseline's error, and eq. 4 itself: the image of the true mid-height
// centre maps back exactly; the true mask's pixel centroid (what a perfect
// vote localisation would give) does not, by the visible side's offset.
void HeldOut::add_eq4_checks(const sim::StereoFrame& f, std::uint16_t id, const Placement& at,
                             const Eigen::Vector2d& truth) {
  res_.image_localisation_error_mm.push_back(
      1000 * (perception::apply_homography(at.h_mid, at.whole.pixel) - truth).norm());
  const Eigen::Vector3d centre(truth.x(), truth.y(), at.mid_height);
  const Eigen::Vector2d centre_px = s_.rig.left.project(s_.rig.table_from_left.inverse() * centre);
  res_.homography_error_mm.push_back(
      1000 * (perception::apply_homography(at.h_mid, centre_px) - truth).norm());
  const auto mask = perception::label_mask(f.ids, id);
  Eigen::Vector2d mask_px = Eigen::Vector2d::Zero();
  double n = 0;
  for (int v = 0; v < mask.height; ++v) {
    for (int u = 0; u < mask.width; ++u) {
      if (mask.at(u, v)) mask_px += Eigen::Vector2d(u, v), n += 1;
    }
  }
  res_.mask_centroid_error_mm.push_back(
      1000 * (perception::apply_homography(at.h_mid, mask_px / n) - truth).norm());
}

void HeldOut::write_pictures(const sim::StereoFrame& f, const api::ImageGray8& mask,
                             const std::string& name, const api::ObjectModel& features,
                             const Placement& at) {
  const std::string stem =
      o_.pictures_dir + "/view" + std::to_string(res_.localisation_error_mm.size()) + "_" + name;
  perception::write_image(perception::mask_picture(f.left, mask), stem + "_mask.png");
  perception::write_image(
      perception::vote_matrix_picture(votes_, o_.width, o_.height, &at.loc.pixel),
      stem + "_votes.png");
  perception::write_image(perception::hue_histogram_picture(features.hue_histogram),
                          stem + "_hue.png");
  perception::write_image(perception::cch_picture(features.cch), stem + "_cch.png");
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
  Setup setup(o);
  ObjectEvalResult res;
  Trained trained = train(setup, res);
  HeldOut held_out(setup, trained, res);
  for (int i = 0; i < o.test_scenes; ++i)
    held_out.add_scene(o.test_first_seed + static_cast<std::uint64_t>(i));
  if (!res.localisation_error_mm.empty())
    res.localise_ms =
        1000 * held_out.localise_s() / static_cast<double>(res.localisation_error_mm.size());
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
