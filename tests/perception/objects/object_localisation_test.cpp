#include "pbd/perception/objects/object_localisation.hpp"

#include <gtest/gtest.h>

#include <limits>

#include "pbd/perception/attention/attention.hpp"
#include "pbd/perception/error/error.hpp"
#include "pbd/perception/scene/evaluation.hpp"
#include "pbd/perception/scene/pipeline.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::perception {
namespace {

template <class F>
ErrorCode code_of(F&& f) {
  try {
    f();
  } catch (const PerceptionError& e) {
    return e.code();
  }
  return ErrorCode::kIo;  // (nothing thrown: fails the EXPECT_EQ below)
}

// One rendered scene (no hand): each visible object's CCH, learnt from its
// true mask in another render of it, is localised in the stereo regions.
TEST(LocateObject, PlacesEachObjectOfASceneFromItsColourModel) {
  const auto rig = sim::head_stereo_rig(280, 200);
  const auto cat = api::load_object_catalog(api::default_object_catalog_path());
  const sim::StereoRenderer renderer(rig, cat);
  sim::SceneSamplerOptions so;
  so.occluder_probability = 0;
  const auto scene = sim::sample_scene(cat, 4242, so);
  const auto model_frame = renderer.render(scene, 1);  // the models' view: other noise
  const auto f = renderer.render(scene, 2);
  const api::ImageGray8 all;
  const auto palette = kmeans_palette({&model_frame.left}, {&all}, 10, 3);
  PipelineOptions po;
  po.update_map = false;
  StereoPipeline pipeline(rig, po);
  const auto frame = pipeline.process(f.left, f.right);
  ASSERT_TRUE(frame) << frame.error().message;
  const auto& seg = frame.value().scene;
  const auto region_models = describe_regions(f.left, seg, palette);
  ASSERT_EQ(region_models.size(), seg.objects.size());
  const auto mask = candidate_mask(seg, f.left.width, f.left.height);
  TemplateMatchOptions tmo;
  tmo.iterations = 20;
  const TemplateMatcher matcher(cat.objects, tmo);
  CchScanner scanner(palette, 10, ScanOptions{24, 24, 4});
  scanner.set_image(f.left, &mask);
  VoteMatrix votes;
  int placed = 0, near = 0, sure = 0, sure_near = 0;
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    const auto id = static_cast<std::uint16_t>(sim::kFirstObjectId + k);
    const auto truth_mask = label_mask(model_frame.ids, id);
    if (std::count(truth_mask.data.begin(), truth_mask.data.end(), 255) < 300) continue;
    auto object = describe_region(model_frame.left, truth_mask, palette);
    scanner.votes(object.cch, votes);
    const auto at = locate_object(votes, object, seg, region_models, frame.value().cloud, rig,
                                  matcher, scene.objects[k].model);
    ++placed;
    const double err =
        (at.position - f.objects[k].table_from_object.translation()).head<2>().norm();
    near += err <= 0.02 ? 1 : 0;
    if (at.source == LocationSource::kRegionTemplate) {
      EXPECT_GE(at.region, 0);
      EXPECT_LT(static_cast<std::size_t>(at.region), seg.objects.size());
      EXPECT_GT(at.support.facing, 0);
    } else {
      EXPECT_EQ(at.doubt, LocationDoubt::kNoRegion)
          << "a position from the votes alone is never sure";
    }
    sure += at.sure() ? 1 : 0;
    sure_near += at.sure() && err <= 0.02 ? 1 : 0;
  }
  ASSERT_GE(placed, 3);
  EXPECT_GE(near, placed - 1);
  // No hand in the scene: the fits are seen, and a sure position is right.
  EXPECT_GE(sure, placed - 1);
  EXPECT_EQ(sure_near, sure);

  // Bad input: typed errors naming the field.
  EXPECT_EQ(code_of([&] {
              (void)locate_object(VoteMatrix{}, region_models[0], seg, region_models,
                                  frame.value().cloud, rig, matcher, 0);
            }),
            ErrorCode::kBadOption);
  EXPECT_EQ(code_of([&] {
              (void)locate_object(votes, region_models[0], seg, {}, frame.value().cloud, rig,
                                  matcher, 0);
            }),
            ErrorCode::kBadOption);
  EXPECT_EQ(code_of([&] {
              (void)locate_object(votes, region_models[0], seg, region_models, frame.value().cloud,
                                  rig, matcher, 99);
            }),
            ErrorCode::kBadOption);
  ObjectLocalisationOptions bad;
  bad.vote_tie = 1.0;
  EXPECT_EQ(code_of([&] {
              (void)locate_object(votes, region_models[0], seg, region_models, frame.value().cloud,
                                  rig, matcher, 0, bad);
            }),
            ErrorCode::kBadOption);
  for (double ObjectLocalisationOptions::*field :
       {&ObjectLocalisationOptions::max_colour_distance,
        &ObjectLocalisationOptions::floating_colour_distance,
        &ObjectLocalisationOptions::rival_colour_tie, &ObjectLocalisationOptions::slide_gain,
        &ObjectLocalisationOptions::rival_colour_ratio,
        &ObjectLocalisationOptions::rival_near_vote_tie}) {
    ObjectLocalisationOptions negative;
    negative.*field = -0.1;
    EXPECT_EQ(code_of([&] {
                (void)locate_object(votes, region_models[0], seg, region_models,
                                    frame.value().cloud, rig, matcher, 0, negative);
              }),
              ErrorCode::kBadOption);
  }
  EXPECT_EQ(code_of([&] { (void)candidate_mask(seg, 10, 10); }), ErrorCode::kImageSize);
  for (double ObjectLocalisationOptions::*field :
       {&ObjectLocalisationOptions::support_tolerance_m,
        &ObjectLocalisationOptions::min_seen_fraction,
        &ObjectLocalisationOptions::max_through_fraction,
        &ObjectLocalisationOptions::max_fit_rmse_m, &ObjectLocalisationOptions::rival_vote_tie,
        &ObjectLocalisationOptions::slide_start, &ObjectLocalisationOptions::ambiguity_m,
        &ObjectLocalisationOptions::rival_colour_ratio,
        &ObjectLocalisationOptions::rival_near_vote_tie}) {
    ObjectLocalisationOptions out_of_range;
    const bool positive = field == &ObjectLocalisationOptions::support_tolerance_m ||
                          field == &ObjectLocalisationOptions::max_fit_rmse_m ||
                          field == &ObjectLocalisationOptions::ambiguity_m;
    out_of_range.*field = positive ? 0.0 : 1.5;
    EXPECT_EQ(code_of([&] {
                (void)locate_object(votes, region_models[0], seg, region_models,
                                    frame.value().cloud, rig, matcher, 0, out_of_range);
              }),
              ErrorCode::kBadOption);
  }
}

// The template of a rendered object at its true pose is seen; moved beside
// it onto bare table the image sees through it; pushed behind a nearer
// object it is hidden. fit_doubt() names each.
TEST(FitSupport, TellsASeenFitFromOneSeenThroughOrHidden) {
  const auto rig = sim::head_stereo_rig(280, 200);
  const auto cat = api::load_object_catalog(api::default_object_catalog_path());
  const sim::StereoRenderer renderer(rig, cat);
  sim::Scene scene;
  sim::PlacedObject front, back;
  front.model = cat.index_of("rice");
  front.pose.translation() = Eigen::Vector3d(0.0, 0.10, 0);
  back.model = cat.index_of("soda");
  back.pose.translation() =
      Eigen::Vector3d(0.0, 0.25, 0);  // behind the rice packet, seen from the head
  scene.objects = {front, back};
  const auto f = renderer.render(scene, 5);
  PipelineOptions po;
  po.update_map = false;
  StereoPipeline pipeline(rig, po);
  const auto frame = pipeline.process(f.left, f.right);
  ASSERT_TRUE(frame) << frame.error().message;
  const auto& cloud = frame.value().cloud;
  const TemplateMatcher matcher(cat.objects);
  const auto& rice = matcher.templates()[front.model];
  const ObjectLocalisationOptions o;

  const auto at_truth =
      fit_support(rice, f.objects[0].table_from_object, rig, cloud, o.support_tolerance_m);
  EXPECT_GT(at_truth.facing, 50);
  EXPECT_GE(at_truth.seen_fraction(), 0.7);
  EXPECT_LE(at_truth.through_fraction(), 0.1);
  TemplateMatch fit;
  fit.table_from_object = f.objects[0].table_from_object;
  fit.rmse_m = 0.004;
  EXPECT_EQ(fit_doubt(fit, at_truth, o), LocationDoubt::kNone);
  fit.rmse_m = 0.03;
  EXPECT_EQ(fit_doubt(fit, at_truth, o), LocationDoubt::kLooseFit);
  fit.rmse_m = 0.004;

  Eigen::Isometry3d beside = f.objects[0].table_from_object;
  beside.translation().x() += 0.25;  // bare table there
  const auto off = fit_support(rice, beside, rig, cloud, o.support_tolerance_m);
  EXPECT_GE(off.through_fraction(), 0.6);
  EXPECT_EQ(fit_doubt(fit, off, o), LocationDoubt::kContradicted);

  // The soda can's lower part is behind the rice packet.
  const auto& soda = matcher.templates()[back.model];
  const auto behind =
      fit_support(soda, f.objects[1].table_from_object, rig, cloud, o.support_tolerance_m);
  EXPECT_GE(static_cast<double>(behind.hidden) / std::max(1, behind.facing), 0.5);
  EXPECT_EQ(fit_doubt(fit, behind, o), LocationDoubt::kHidden);

  EXPECT_EQ(code_of([&] { (void)fit_support(rice, beside, rig, cloud, 0.0); }),
            ErrorCode::kBadOption);
  TemplateSurface broken = rice;
  broken.normals.pop_back();
  EXPECT_EQ(code_of([&] { (void)fit_support(broken, beside, rig, cloud, 0.015); }),
            ErrorCode::kBadOption);
}

// What pbd-eval objects' validation and held-out scenes are seen with: the
// head rig, the catalogue, the attention analysis's depth and table options
// and templates; scenes sampled with a hand over half of them.
struct EvalScenes {
  api::StereoRig rig = sim::head_stereo_rig(280, 200);
  api::ObjectCatalog cat = api::load_object_catalog(api::default_object_catalog_path());
  sim::StereoRenderer renderer{rig, cat};
  AttentionOptions attention;
  StereoPipeline pipeline{rig, options(attention)};
  TemplateMatcher matcher{cat.objects, attention.templates};
  sim::SceneSamplerOptions so = sampler();

  static PipelineOptions options(const AttentionOptions& a) {
    PipelineOptions po;
    po.depth = a.depth;
    po.table = a.table;
    po.update_map = false;
    return po;
  }
  static sim::SceneSamplerOptions sampler() {
    sim::SceneSamplerOptions o;
    o.occluder_probability = 0.5;
    return o;
  }
};

// Two cups, one colour: their regions tie in votes and colour. A region
// recognised as another object (region_models' labels) loses the tie to
// one that is not; a region named the object itself, or not recognised,
// keeps it. Either way the other cup is a rival, so the position is in
// doubt (recognition may have named a cup's region wrongly). A winner named
// another object is kOtherObject; a region much nearer in colour with
// votes not far below the winner's is a rival.
TEST(LocateObject, ARegionRecognisedAsAnotherObjectLosesATie) {
  EvalScenes e;
  sim::Scene scene;
  for (const double x : {-0.12, 0.12}) {
    sim::PlacedObject cup;
    cup.model = e.cat.index_of("cup");
    cup.pose.translation() = Eigen::Vector3d(x, 0.15, 0);
    scene.objects.push_back(cup);
  }
  const auto model_frame = e.renderer.render(scene, 1);
  const auto f = e.renderer.render(scene, 2);
  const api::ImageGray8 all;
  const auto palette = kmeans_palette({&model_frame.left}, {&all}, 10, 3);
  const auto frame = e.pipeline.process(f.left, f.right);
  ASSERT_TRUE(frame) << frame.error().message;
  const auto& seg = frame.value().scene;
  auto region_models = describe_regions(f.left, seg, palette);
  auto object =
      describe_region(model_frame.left, label_mask(model_frame.ids, sim::kFirstObjectId), palette);
  object.label = "cup";
  const auto mask = candidate_mask(seg, f.left.width, f.left.height);
  CchScanner scanner(palette, 10, ScanOptions{24, 24, 4});
  scanner.set_image(f.left, &mask);
  VoteMatrix votes;
  scanner.votes(object.cch, votes);
  const auto& cloud = frame.value().cloud;
  // The cup nearest a position, by index into scene.objects.
  auto cup_at = [&](const Eigen::Vector3d& p) {
    const double d0 = (p - f.objects[0].table_from_object.translation()).head<2>().norm();
    const double d1 = (p - f.objects[1].table_from_object.translation()).head<2>().norm();
    EXPECT_LT(std::min(d0, d1), 0.02) << "placed on neither cup";
    return d0 < d1 ? 0 : 1;
  };

  const auto plain = locate_object(votes, object, seg, region_models, cloud, e.rig, e.matcher,
                                   scene.objects[0].model);
  ASSERT_GE(plain.region, 0);
  EXPECT_EQ(plain.doubt, LocationDoubt::kRival);
  const int first = cup_at(plain.position);

  for (const char* label : {"cup", kUnknownLabel}) {
    region_models[static_cast<std::size_t>(plain.region)].label = label;
    const auto named = locate_object(votes, object, seg, region_models, cloud, e.rig, e.matcher,
                                     scene.objects[0].model);
    EXPECT_EQ(named.region, plain.region) << label;
  }

  region_models[static_cast<std::size_t>(plain.region)].label = "pack";
  const auto other = locate_object(votes, object, seg, region_models, cloud, e.rig, e.matcher,
                                   scene.objects[0].model);
  ASSERT_GE(other.region, 0);
  EXPECT_NE(other.region, plain.region);
  EXPECT_EQ(cup_at(other.position), 1 - first);
  EXPECT_EQ(other.doubt, LocationDoubt::kRival);
  // Both regions named another object: the winner is another object's.
  for (auto& m : region_models) m.label = "pack";
  EXPECT_EQ(locate_object(votes, object, seg, region_models, cloud, e.rig, e.matcher,
                          scene.objects[0].model)
                .doubt,
            LocationDoubt::kOtherObject);
  for (auto& m : region_models) m.label.clear();
  region_models[static_cast<std::size_t>(plain.region)].label = "pack";

  // The other cup's region with votes 78 % of the winner's (no tie) but the
  // object's very colour model: a rival much nearer in colour.
  {
    std::size_t loser = 0;
    while (static_cast<int>(loser) == plain.region || seg.objects[loser].points < 30) ++loser;
    auto weaker = votes;
    for (int row = 0; row < votes.rows; ++row) {
      for (int col = 0; col < votes.cols; ++col) {
        const Eigen::Vector2d c = votes.window_centre(col, row);
        const int u = static_cast<int>(std::lround(c.x())),
                  v = static_cast<int>(std::lround(c.y()));
        if (u >= 0 && v >= 0 && u < f.left.width && v < f.left.height &&
            seg.objects[loser].mask.at(u, v) != 0) {
          weaker.votes[static_cast<std::size_t>(row * votes.cols + col)] *= 0.78;
        }
      }
    }
    auto models = region_models;
    for (auto& m : models) m.label.clear();
    models[loser] = object;
    models[loser].label.clear();
    const auto near =
        locate_object(weaker, object, seg, models, cloud, e.rig, e.matcher, scene.objects[0].model);
    EXPECT_EQ(near.region, plain.region);
    EXPECT_EQ(near.doubt, LocationDoubt::kRival);
    ObjectLocalisationOptions no_ratio;
    no_ratio.rival_colour_ratio = 0;
    const auto unchecked = locate_object(weaker, object, seg, models, cloud, e.rig, e.matcher,
                                         scene.objects[0].model, no_ratio);
    EXPECT_EQ(unchecked.region, plain.region);
    EXPECT_NE(unchecked.doubt, LocationDoubt::kRival) << "the 78 % votes alone made it a rival";
  }

  // An object without a label ignores the regions' labels.
  auto unnamed = object;
  unnamed.label.clear();
  EXPECT_EQ(locate_object(votes, unnamed, seg, region_models, cloud, e.rig, e.matcher,
                          scene.objects[0].model)
                .region,
            plain.region);

  // settle_fit() without the search: the first fit and its fit_doubt().
  const auto& region = seg.objects[static_cast<std::size_t>(plain.region)];
  const auto fit = fit_template(e.matcher, scene.objects[0].model, region, seg, cloud, e.rig, {});
  ASSERT_TRUE(fit.has_value());
  ObjectLocalisationOptions no_search;
  no_search.slide_gain = std::numeric_limits<double>::infinity();
  const auto kept =
      settle_fit(e.matcher, scene.objects[0].model, region, seg, cloud, e.rig, *fit, no_search);
  EXPECT_TRUE(kept.match.table_from_object.isApprox(fit->table_from_object));
  const auto support =
      fit_support(e.matcher.templates()[scene.objects[0].model], fit->table_from_object, e.rig,
                  cloud, no_search.support_tolerance_m);
  EXPECT_EQ(kept.support.seen, support.seen);
  EXPECT_EQ(kept.doubt, fit_doubt(*fit, support, no_search));
  // Bad input names the field.
  auto field_of = [&](const ObjectLocalisationOptions& o, std::size_t index) {
    try {
      (void)settle_fit(e.matcher, index, region, seg, cloud, e.rig, *fit, o);
    } catch (const PerceptionError& err) {
      return std::string(err.field());
    }
    return std::string("(nothing thrown)");
  };
  EXPECT_EQ(field_of({}, 99), "template_index");
  for (const double bad : {0.0, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    ObjectLocalisationOptions o;
    o.slide_start = bad;
    EXPECT_EQ(field_of(o, 0), "slide_start") << bad;
  }
  ObjectLocalisationOptions o;
  o.slide_gain = -0.1;
  EXPECT_EQ(field_of(o, 0), "slide_gain");
  o = {};
  o.ambiguity_m = 0;
  EXPECT_EQ(field_of(o, 0), "ambiguity_m");
}

// Each `label` object of the scene of `seed` (EvalScenes' sampler) located
// with each of `options`, its colour model from another render of the scene
// (other noise): per object, the locations and the true position.
struct Located {
  std::vector<ObjectLocation> at;  ///< one per option set
  Eigen::Vector2d truth;           ///< table frame, m
};
std::vector<Located> locate_each(EvalScenes& e, std::uint64_t seed, const char* label,
                                 const std::vector<ObjectLocalisationOptions>& options) {
  const auto scene = sim::sample_scene(e.cat, seed, e.so);
  const auto model_frame = e.renderer.render(scene, seed + 1);
  const auto f = e.renderer.render(scene, seed);
  const api::ImageGray8 all;
  const auto palette = kmeans_palette({&model_frame.left}, {&all}, 10, 3);
  const auto frame = e.pipeline.process(f.left, f.right);
  std::vector<Located> out;
  EXPECT_TRUE(frame) << frame.error().message;
  if (!frame) return out;
  const auto& seg = frame.value().scene;
  const auto region_models = describe_regions(f.left, seg, palette);
  const auto mask = candidate_mask(seg, f.left.width, f.left.height);
  CchScanner scanner(palette, 10, ScanOptions{24, 24, 4});
  scanner.set_image(f.left, &mask);
  VoteMatrix votes;
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    if (scene.objects[k].model != e.cat.index_of(label)) continue;
    auto object = describe_region(
        model_frame.left,
        label_mask(model_frame.ids, static_cast<std::uint16_t>(sim::kFirstObjectId + k)), palette);
    object.label = label;
    scanner.votes(object.cch, votes);
    Located l;
    for (const auto& o : options)
      l.at.push_back(locate_object(votes, object, seg, region_models, frame.value().cloud, e.rig,
                                   e.matcher, scene.objects[k].model, o));
    l.truth = f.objects[k].table_from_object.translation().head<2>();
    out.push_back(std::move(l));
  }
  return out;
}

// Validation views (seeds 7024, 7077, 7078) whose fit slid 40-50 mm along
// a region that merged the object with a neighbour: started half a
// footprint radius off, a fit the depth image bears out better lies within
// 20 mm of the truth. The first fit's doubt stays (the search must not
// make a doubtful view sure).
TEST(LocateObject, AFitSlidAlongAMergedRegionIsFoundAgain) {
  EvalScenes e;
  ObjectLocalisationOptions no_search;
  no_search.slide_gain = std::numeric_limits<double>::infinity();
  int slid = 0, kept_doubt = 0;
  for (const auto& [seed, label] :
       {std::pair<std::uint64_t, const char*>{7024, "rice"}, {7077, "dish"}, {7078, "rice"}}) {
    for (const auto& l : locate_each(e, seed, label, {no_search, {}})) {
      const double e0 = (l.at[0].position.head<2>() - l.truth).norm(),
                   e1 = (l.at[1].position.head<2>() - l.truth).norm();
      std::printf("seed %llu %s: %.1f mm off without the search, %.1f mm with it\n",
                  static_cast<unsigned long long>(seed), label, 1000 * e0, 1000 * e1);
      if (e0 > 0.02 && e1 <= 0.02) ++slid;
      EXPECT_LE(e1, std::max(e0, 0.02)) << "seed " << seed;
      // A doubt of the fit itself (not kRival, which comes after it) stays.
      if (l.at[0].doubt != LocationDoubt::kNone && l.at[0].doubt != LocationDoubt::kRival) {
        EXPECT_EQ(l.at[1].doubt, l.at[0].doubt) << "seed " << seed;
        ++kept_doubt;
      }
    }
  }
  EXPECT_EQ(slid, 3);
  EXPECT_GE(kept_doubt, 1) << "no view in doubt before the search: the doubt rule went untested";
}

// Seed 9154 (an earlier held-out set): a plate whose right side the pack
// hides. Its fit slides 28 mm along what is hidden and looked sure; a fit
// of the slide search 44 mm away looks as good, so it is ambiguous.
TEST(LocateObject, APlateThatSlidesWithAsGoodALookIsAmbiguous) {
  EvalScenes e;
  ObjectLocalisationOptions unchecked;
  unchecked.ambiguity_m = 1e9;
  const auto located = locate_each(e, 9154, "plate", {unchecked, {}});
  ASSERT_EQ(located.size(), 1u);
  const auto& l = located[0];
  const double err = (l.at[1].position.head<2>() - l.truth).norm();
  std::printf("plate %.1f mm off, %s\n", 1000 * err,
              l.at[0].sure() ? "sure unchecked" : "in doubt unchecked");
  EXPECT_TRUE(l.at[0].sure());
  EXPECT_GT(err, 0.02);
  EXPECT_EQ(l.at[1].doubt, LocationDoubt::kAmbiguous);
  EXPECT_TRUE(l.at[1].position.isApprox(l.at[0].position));
}

// Oranges of validation scenes whose free (6-DOF) fit turned the sphere by
// 30-37 degrees about its centre: a good-looking fit whose origin, the
// centre of its foot, lay 21-24 mm off. Fitted upright, each lies within
// 10 mm and stands straight.
TEST(FitTemplate, FitsAnOrangeUprightSoItsFootStaysUnderIt) {
  EvalScenes e;
  const std::size_t orange = e.cat.index_of("orange");
  int fitted = 0;
  for (const std::uint64_t seed : {7105, 7118, 7132}) {
    const auto scene = sim::sample_scene(e.cat, seed, e.so);
    const auto f = e.renderer.render(scene, seed);
    const auto frame = e.pipeline.process(f.left, f.right);
    ASSERT_TRUE(frame) << frame.error().message;
    for (std::size_t k = 0; k < scene.objects.size(); ++k) {
      if (scene.objects[k].model != orange) continue;
      const auto truth = label_mask(f.ids, static_cast<std::uint16_t>(sim::kFirstObjectId + k));
      const ObjectRegion* region = nullptr;
      double best_iou = 0.5;
      for (const auto& r : frame.value().scene.objects) {
        const double iou = mask_iou(r.mask, truth);
        if (iou > best_iou) best_iou = iou, region = &r;
      }
      ASSERT_NE(region, nullptr) << "seed " << seed << ": no stereo region of the orange";
      const auto m = fit_template(e.matcher, orange, *region, frame.value().scene,
                                  frame.value().cloud, e.rig, {});
      ASSERT_TRUE(m.has_value());
      const Eigen::Vector3d at = m->table_from_object.translation(),
                            real = f.objects[k].table_from_object.translation();
      EXPECT_LT((at - real).head<2>().norm(), 0.010) << "seed " << seed;
      EXPECT_NEAR(m->table_from_object.linear()(2, 2), 1.0, 1e-9)
          << "seed " << seed << ": the fit tilts";
      ++fitted;
    }
  }
  EXPECT_EQ(fitted, 3);
}

// Validation seed 7080: a plate mostly behind a rice packet and cut by the
// stereo's blind left columns. Its fit slides into the blind band (the
// image cannot show it there) and looked sure, 142 mm off; its middle is
// not shown, so it is in doubt.
TEST(FitSupport, AFitWhoseMiddleTheDepthImageCannotShowIsInDoubt) {
  EvalScenes e;
  const std::size_t plate = e.cat.index_of("plate");
  const auto scene = sim::sample_scene(e.cat, 7080, e.so);
  const auto f = e.renderer.render(scene, 7080);
  const auto frame = e.pipeline.process(f.left, f.right);
  ASSERT_TRUE(frame) << frame.error().message;
  const auto& cloud = frame.value().cloud;
  const ObjectLocalisationOptions o;
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    if (scene.objects[k].model != plate) continue;
    const auto truth = label_mask(f.ids, static_cast<std::uint16_t>(sim::kFirstObjectId + k));
    int fits = 0;
    for (const auto& r : frame.value().scene.objects) {
      if (mask_iou(r.mask, truth) < 0.2) continue;
      const auto m = fit_template(e.matcher, plate, r, frame.value().scene, cloud, e.rig, {});
      ASSERT_TRUE(m.has_value());
      const auto s = fit_support(e.matcher.templates()[plate], m->table_from_object, e.rig, cloud,
                                 o.support_tolerance_m);
      const double err =
          (m->table_from_object.translation() - f.objects[k].table_from_object.translation())
              .head<2>()
              .norm();
      std::printf("plate fit %.1f mm off, seen %.2f, through %.2f, middle shown %d\n", 1000 * err,
                  s.seen_fraction(), s.through_fraction(), s.middle_shown ? 1 : 0);
      if (err > 0.02) {
        EXPECT_NE(fit_doubt(*m, s, o), LocationDoubt::kNone)
            << "sure and " << 1000 * err << " mm off";
      }
      ++fits;
    }
    EXPECT_GE(fits, 1);
  }
  // At the true pose of an object in full view the middle is shown.
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    if (scene.objects[k].model == e.cat.index_of("bottle")) {
      EXPECT_TRUE(fit_support(e.matcher.templates()[scene.objects[k].model],
                              f.objects[k].table_from_object, e.rig, cloud, o.support_tolerance_m)
                      .middle_shown);
    }
  }
}

// A rice packet (a box 1.5 times longer than wide) whose end the image
// does not show can slide along its long side or turn 90 degrees with a
// good-looking fit: validation seeds 7045 (turned, 57.7 mm off) and 7156
// (slid along the image border, 37.9 mm off) were sure. Each end (outer
// quarter) must show seen samples (FitSupport::ends_seen).
TEST(FitSupport, AnElongatedFitWhoseEndIsNotSeenIsInDoubt) {
  EvalScenes e;
  const std::size_t rice = e.cat.index_of("rice");
  const ObjectLocalisationOptions o;
  int wrong = 0, ends_unseen = 0;
  for (const std::uint64_t seed : {7045u, 7156u}) {
    const auto scene = sim::sample_scene(e.cat, seed, e.so);
    const auto f = e.renderer.render(scene, seed);
    const auto frame = e.pipeline.process(f.left, f.right);
    ASSERT_TRUE(frame) << frame.error().message;
    const auto& cloud = frame.value().cloud;
    for (std::size_t k = 0; k < scene.objects.size(); ++k) {
      if (scene.objects[k].model != rice) continue;
      // At the true pose of a packet the image shows whole, both ends are seen.
      const auto at_truth = fit_support(e.matcher.templates()[rice], f.objects[k].table_from_object,
                                        e.rig, cloud, o.support_tolerance_m);
      const auto truth = label_mask(f.ids, static_cast<std::uint16_t>(sim::kFirstObjectId + k));
      for (const auto& r : frame.value().scene.objects) {
        if (mask_iou(r.mask, truth) < 0.2) continue;
        const auto m = fit_template(e.matcher, rice, r, frame.value().scene, cloud, e.rig, {});
        ASSERT_TRUE(m.has_value());
        const auto s = fit_support(e.matcher.templates()[rice], m->table_from_object, e.rig, cloud,
                                   o.support_tolerance_m);
        const double err =
            (m->table_from_object.translation() - f.objects[k].table_from_object.translation())
                .head<2>()
                .norm();
        std::printf(
            "seed %llu rice fit %.1f mm off, seen %.2f, through %.2f, ends seen %d (at the truth "
            "%d)\n",
            static_cast<unsigned long long>(seed), 1000 * err, s.seen_fraction(),
            s.through_fraction(), s.ends_seen ? 1 : 0, at_truth.ends_seen ? 1 : 0);
        if (err > 0.02) {
          ++wrong;
          ends_unseen += !s.ends_seen;
          EXPECT_NE(fit_doubt(*m, s, o), LocationDoubt::kNone)
              << "seed " << seed << ": sure and " << 1000 * err << " mm off";
        } else if (at_truth.seen_fraction() > 0.9) {
          EXPECT_TRUE(s.ends_seen)
              << "seed " << seed << ": a fit within 20 mm of a packet in full view";
        }
      }
    }
  }
  EXPECT_GE(wrong, 1) << "the seeds no longer give a wrong fit: the test shows nothing";
  EXPECT_GE(ends_unseen, 1);
}

TEST(PlaneHomography, MapsTheImageOfAPlanePointBackOntoIt) {
  const auto rig = sim::head_stereo_rig(280, 200);
  for (const double z : {0.0, 0.05, 0.1}) {
    const Eigen::Matrix3d h = plane_homography(rig, z);
    for (const Eigen::Vector2d& xy :
         {Eigen::Vector2d(0.1, 0.2), Eigen::Vector2d(-0.25, 0.0), Eigen::Vector2d(0.0, 0.35)}) {
      const Eigen::Vector2d px =
          rig.left.project(rig.table_from_left.inverse() * Eigen::Vector3d(xy.x(), xy.y(), z));
      EXPECT_LT((apply_homography(h, px) - xy).norm(), 1e-9);
    }
  }
}

}  // namespace
}  // namespace pbd::perception
