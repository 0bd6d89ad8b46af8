#pragma once

// Where a known object is in a new scene (Ekvall & Kragic §IV.B.3, with the
// stereo regions of Ogawara et al. §3.4). Scanning the whole image lets a
// similar-coloured distractor, the table's colour or the hand win the vote,
// so the object's CCH is scanned only over the stereo pipeline's regions
// (candidate_mask()). A region can win only when the colour model of its
// whole mask is near the object's (max_colour_distance: another object's
// region that holds the strongest vote is not the object) and it stands on
// the table or its foot is hidden behind something nearer (an object behind
// another floats in the cloud); a floating region (the hand, the arm, an
// object whose lower part the stereo lost) only when its colour is nearer
// still (floating_colour_distance). Of those, the region holding the
// strongest vote is the object's (regions whose votes come close compete on
// colour, and one recognised as another object loses); the votes localised inside it, through the
// screen-to-table homography of eq. 4 at the object's mid-height, start 3D template matching of the
// object's template against the region's points, which gives the table position. Without a winning
// region the votes' localisation through eq. 4 is the answer. Either way the result says whether it
// can be trusted (LocationDoubt): the fitted template must be seen, not seen through, and fit
// closely; otherwise it is a guess the caller must not act on as if it were sure. Figures: pbd-eval
// objects.

#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <vector>

#include "pbd/api/camera.hpp"
#include "pbd/api/object_model.hpp"
#include "pbd/perception/objects/colour_histograms.hpp"
#include "pbd/perception/objects/object_recognition.hpp"
#include "pbd/perception/objects/template_matching.hpp"
#include "pbd/perception/scene/cloud.hpp"
#include "pbd/perception/scene/table.hpp"

namespace pbd::perception {

/// Screen -> table homography of the horizontal plane z = `z_m` (table
/// frame, m) for the rig's left camera, from the images of four points of
/// that plane (eq. 4): H * (u, v, 1) ~ (x, y, 1), x and y in m.
[[nodiscard]] Eigen::Matrix3d plane_homography(const api::StereoRig& rig, double z_m);

/// How an object is localised.
struct ObjectLocalisationOptions {
  double grow_fraction = 0.6;  ///< localise()'s region-growing threshold, (0, 1]
  /// A region takes part when it has at least this many points.
  int min_region_points = 30;
  double min_height_m = 0.012;  ///< the segmentation's TableOptions::min_height_m (what "stands on
                                ///< the table" is measured from), m
  /// Template matching is given the region's points within the template's
  /// footprint radius plus this of the start (horizontally) and at most this
  /// above its top: a neighbour merged into the region and the hand over it
  /// stay out, m (> 0).
  double crop_margin_m = 0.02;
  /// Regions whose strongest vote is within this fraction of the best
  /// region's compete on the colour model of their whole mask: the nearest
  /// to the object's (model_distance()) wins; in [0, 1), 0: the strongest vote alone.
  double vote_tie = 0.15;
  /// A region farther than this from the object's colour model
  /// (model_distance() of its whole mask, describe_regions()) never wins:
  /// it is another object's, whatever its votes (>= 0; chosen on the
  /// validation seeds 7000-7079, where correctly placed views reach 0.10
  /// and hand regions lie over 0.10).
  double max_colour_distance = 0.13;
  /// A region that neither stands on the table nor has its foot hidden
  /// (most of its lowest points' feet on the table out of the camera's
  /// view) wins only when its colour model is within this of the object's:
  /// the hand or the arm stays out, an object whose lower part the stereo
  /// lost does not (>= 0).
  double floating_colour_distance = 0.05;
  /// A fitted template sample counts as seen where the depth image's point
  /// at its pixel lies within this of its depth along the camera's axis
  /// (fit_support()), m (> 0).
  double support_tolerance_m = 0.015;
  /// A location is in doubt (LocationDoubt) when less than this fraction of
  /// the fitted template's samples facing the camera are seen (the rest
  /// hidden behind something nearer or seen through): an object mostly
  /// hidden by the hand or another object, or cut by the image border, lets
  /// the template slide along the hidden part; in [0, 1].
  double min_seen_fraction = 0.4;
  /// ... or when more than this fraction of them are seen through (the
  /// image shows what lies behind where the template's surface would be:
  /// the template was placed where the object is not); in [0, 1].
  double max_through_fraction = 0.3;
  /// ... or when the fit's RMSE (TemplateMatch::rmse_m) is over this: the
  /// region merged the object with a neighbour or the hand, and the crop
  /// did not separate them, m (> 0). The three chosen on validation seeds
  /// 7000-7159 (correctly placed views: a seen fraction mostly over 0.5,
  /// seen-through rarely over 0.3, RMSE 3-8 mm).
  double max_fit_rmse_m = 0.012;
  /// ... or when another region that may win has a strongest vote within
  /// rival_vote_tie of the winner's and a colour model within
  /// rival_colour_tie of the winner's distance to the object's, and lies
  /// farther than the footprint radius from the position (kRival: two
  /// objects of one colour, the object itself barely seen); rival_vote_tie
  /// in [0, 1), rival_colour_tie >= 0. Chosen on validation seeds 7000-7159
  /// (1 wrong view of 31 flagged, 1 right one).
  double rival_vote_tie = 0.10;
  double rival_colour_tie = 0.005;
  /// ... or when such a region, not recognised as another object, has a
  /// colour distance under rival_colour_ratio of the winner's (0: never) and a
  /// strongest vote within rival_near_vote_tie of the winner's (an object
  /// lifted by the hand or mostly hidden shows a small region of its very
  /// colour, and a merged region of a near colour takes the votes): in
  /// [0, 1] and [0, 1). Chosen on validation seeds 7160-7399 (1 sure view
  /// flagged of 1630 on 7000-7399, a cup 160 mm off).
  double rival_colour_ratio = 0.5;
  double rival_near_vote_tie = 0.3;
  /// settle_fit()'s search for a fit slid along the object (most where
  /// the region merges it with a neighbour): fits started this fraction of
  /// the footprint radius off the first one along each of its axes, in (0, 1] ...
  double slide_start = 0.5;
  /// ... replace it when one within a footprint radius of it, no looser
  /// (RMSE within max_fit_rmse_m or the first's) and over at least half as
  /// many facing samples, has a seen minus seen-through fraction
  /// (FitSupport) this much higher; >= 0, infinity: no search. Both chosen
  /// on validation seeds 7000-7159 (0.3 and 0.05 did no better).
  double slide_gain = 0.1;
  /// ... and a fit of that search (with those limits, whatever its gain)
  /// farther than this from the result, that the depth image bears out at
  /// least as well, leaves the position ambiguous (LocationDoubt::kAmbiguous):
  /// a flat disc whose sides are hidden slides 30-50 mm with as good a
  /// look, m (> 0). On validation seeds 7000-7159 it flagged 4 of 660
  /// views that were sure and right.
  double ambiguity_m = 0.02;
  RecognitionOptions distance;  ///< weights of model_distance()
  int max_template_points =
      250;  ///< region points given to template matching (evenly subsampled), >= 10
};

/// The union of the masks of `scene`'s regions that take part in
/// localisation (at least min_region_points; 255 on their pixels),
/// `width` x `height`: the mask to scan the image with
/// (CchScanner::set_image()). Throws PerceptionError kImageSize when a
/// region's mask is not that size.
[[nodiscard]] api::ImageGray8 candidate_mask(const TableScene& scene, int width, int height,
                                             const ObjectLocalisationOptions& options = {});

/// The colour model of each region of `scene` over `palette`, as
/// locate_object() takes them: describe_region() of the region's mask
/// eroded by `erode_px` pixels (stereo fattens outlines with background;
/// the mask as it is when fewer than 50 pixels would be left). A region
/// with no pixel pair gets an empty model (no CCH counts). Throws
/// PerceptionError as describe_region() for a bad image or palette.
[[nodiscard]] std::vector<api::ObjectModel> describe_regions(
    const api::ImageRgb8& image, const TableScene& scene,
    const std::vector<Eigen::Vector3d>& palette, const DescribeOptions& options = {},
    int erode_px = 2);

/// Where the position came from.
enum class LocationSource {
  kRegionTemplate = 0,  ///< a stereo region, placed by template matching
  kImageVotes = 1,  ///< the votes' localisation through the homography (no region won, or too few
                    ///< of its points near it)
};

/// How the depth image bears out a template at a pose (fit_support()):
/// counts of its surface samples that face the camera, above the table, and
/// project inside the image onto a pixel with depth.
struct FitSupport {
  int facing = 0;  ///< such samples
  int seen = 0;    ///< ... whose pixel's point lies at their depth (within the tolerance)
  int hidden = 0;  ///< ... whose pixel's point is nearer the camera (an occluder in front)
  int through =
      0;  ///< ... whose pixel's point is farther (the image sees past where the surface would be)
  /// Whether the template's middle (on its axis at half its height)
  /// projects inside the image onto a column with depth: otherwise the
  /// object's middle is cut off (the image border, the stereo's blind
  /// columns) and the fit may slide along what the image cannot show.
  bool middle_shown = false;
  /// For a template at least 1.5 times longer than wide horizontally (the
  /// rice packet): whether both its ends (the outer quarters along its long
  /// side) show a seen sample. Otherwise an end is hidden or off the image
  /// and the fit may slide along the long side. Always true for others.
  bool ends_seen = true;
  /// seen / facing (0 when nothing faces the camera).
  [[nodiscard]] double seen_fraction() const noexcept {
    return facing > 0 ? double(seen) / facing : 0.0;
  }
  /// through / facing (0 when nothing faces the camera).
  [[nodiscard]] double through_fraction() const noexcept {
    return facing > 0 ? double(through) / facing : 0.0;
  }
  /// seen_fraction() - through_fraction(), in [-1, 1]: how well the depth
  /// image bears the pose out, as settle_fit() compares fits.
  [[nodiscard]] double balance() const noexcept { return seen_fraction() - through_fraction(); }
};

/// Whether a location can be trusted, and if not, why: a caller that acts
/// on the position (grasps there, reports it) must check this. A position
/// in doubt is still the best guess, but a demanding caller treats it as
/// "not found".
enum class LocationDoubt {
  kNone = 0,      ///< a region won and the template fitted it well: trust the position
  kNoRegion = 1,  ///< no template fit (LocationSource::kImageVotes): the votes through eq. 4 only
  kHidden = 2,    ///< under min_seen_fraction of the fitted template is seen (mostly hidden), its
                ///< middle is cut off (FitSupport::middle_shown), or an elongated one's end is not
                ///< seen (FitSupport::ends_seen)
  kContradicted =
      3,  ///< over max_through_fraction of it is seen through (placed where the object is not)
  kLooseFit = 4,  ///< its RMSE is over max_fit_rmse_m (a merged region the crop did not separate)
  kRival =
      5,  ///< another region as near in votes and colour, or much nearer in colour, lies away from
          ///< it (rival_vote_tie, rival_colour_tie, rival_colour_ratio, rival_near_vote_tie)
  kAmbiguous = 6,  ///< another fit of the slide search, over ambiguity_m away, is borne out as well
                   ///< (ObjectLocalisationOptions::ambiguity_m)
  kOtherObject = 7,  ///< the winning region is recognised as another object (region_models'
                     ///< labels); the last value
};

/// A localised object.
struct ObjectLocation {
  LocationSource source = LocationSource::kImageVotes;
  LocationDoubt doubt = LocationDoubt::kNoRegion;  ///< kNone only for a well-supported template fit
  /// Of the template at the position (kRegionTemplate), else empty. A fit
  /// that replaced a first fit in doubt keeps that doubt (settle_fit()),
  /// so the support may look better than the doubt says.
  FitSupport support;
  /// True when the position can be trusted (doubt == kNone).
  [[nodiscard]] bool sure() const noexcept { return doubt == LocationDoubt::kNone; }
  int region = -1;     ///< index of the winning region in TableScene::objects, -1 for none
  Localisation image;  ///< localisation of the votes (inside the region when one won), pixels
  /// The object's position: centre of the face it stands on, table frame, m
  /// (z on the table plane for kImageVotes).
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double yaw = 0;  ///< rotation about the table's z from template matching, rad (0 for kImageVotes)
};

/// Fits template `template_index` of `matcher` upright (the object stands
/// on the table: yaw and position only, TemplateMatcher::match()'s
/// `upright`; a free tilt let a sphere's fit turn its origin, the centre
/// of its foot, 20-30 mm off) to the points of `region`
/// (of `scene`, over `cloud`, from `rig`): started at each of `starts`
/// (table frame, m), the middle of the region's extent and, for a region
/// narrower than the template's footprint, with the footprint flush with
/// each side of it; each time given only the region's points within the
/// footprint radius + crop_margin_m of the start and at most crop_margin_m
/// above the template's top, and with template points the depth image
/// could not show (detail: outside it, no depth, behind something nearer
/// by crop_margin_m) not counted against it. The fit with the lowest
/// likelihood among those whose centre lies within the footprint radius of
/// the region's extent (the starts see different crops of the region, and
/// a crop of a few points lets the template slide off it; any fit when
/// none does), or none when no start had 10 points. Throws PerceptionError
/// kBadOption for a bad index or options, kImageSize for a mask not the cloud's size.
[[nodiscard]] std::optional<TemplateMatch> fit_template(
    const TemplateMatcher& matcher, std::size_t template_index, const ObjectRegion& region,
    const TableScene& scene, const PointCloud& cloud, const api::StereoRig& rig,
    const std::vector<Eigen::Vector3d>& starts, const ObjectLocalisationOptions& options = {});

/// How the depth image of `cloud` (organised, from `rig`'s left camera)
/// bears out template `t` at `table_from_object` (table frame): of about
/// 600 of its samples (every n-th), those facing the camera, above the
/// table and inside the image on a pixel with depth, counted as seen (the
/// pixel's point within `tolerance_m` of the sample's depth along the
/// camera's axis), hidden (nearer) or seen through (farther); and whether
/// its middle is shown (FitSupport::middle_shown). Throws
/// PerceptionError kBadOption for tolerance_m <= 0 or normals not one per point.
[[nodiscard]] FitSupport fit_support(const TemplateSurface& t,
                                     const Eigen::Isometry3d& table_from_object,
                                     const api::StereoRig& rig, const PointCloud& cloud,
                                     double tolerance_m);

/// The doubt about fit `m` with support `s` (fit_support()): kContradicted
/// over max_through_fraction seen through, else kHidden under
/// min_seen_fraction seen or with its middle not shown, else kLooseFit for an RMSE over
/// max_fit_rmse_m, else kNone. Throws PerceptionError kBadOption for those options out of range.
[[nodiscard]] LocationDoubt fit_doubt(const TemplateMatch& m, const FitSupport& s,
                                      const ObjectLocalisationOptions& options = {});

/// A template fit judged against the depth image (settle_fit()).
struct SettledFit {
  TemplateMatch match;  ///< the fit kept: the first, or a search fit that replaced it
  FitSupport support;   ///< fit_support() of `match`
  /// fit_doubt() of the first fit when it was in doubt, else of `match`,
  /// then kAmbiguous when another search fit as good lies over ambiguity_m away.
  LocationDoubt doubt = LocationDoubt::kNone;
};

/// Settles fit `first` of template `template_index` to `region` (of
/// `scene`, over `cloud`, from `rig`; fit_template()): a fit slides along
/// the object, most where the region merges it with a neighbour, to where
/// more of the template is hidden or seen through. It is fitted again (4
/// more template fits) from slide_start of its footprint radius (the
/// template's largest horizontal distance from its origin, m) off along
/// each of its horizontal axes; a search fit within a footprint radius of
/// it, no looser (RMSE within max_fit_rmse_m or the first's) and over at
/// least half as many facing samples, whose FitSupport::balance() is
/// slide_gain higher, replaces it (the best such). The doubt: the first
/// fit's fit_doubt() if any (the best of five inflates the balance), else
/// the kept fit's, else kAmbiguous when another such search fit farther
/// than ambiguity_m from it is borne out at least as well. With slide_gain
/// infinite, `first` with its fit_doubt(). Throws PerceptionError
/// kBadOption for a bad index or options out of range, kImageSize for a
/// mask not the cloud's size.
[[nodiscard]] SettledFit settle_fit(const TemplateMatcher& matcher, std::size_t template_index,
                                    const ObjectRegion& region, const TableScene& scene,
                                    const PointCloud& cloud, const api::StereoRig& rig,
                                    const TemplateMatch& first,
                                    const ObjectLocalisationOptions& options = {});

/// Shape histogram of `region` (of `scene`, over `cloud`, from `rig`;
/// Ogawara et al. §3.4, Table 3): every template of `matcher` fitted to the
/// region's points (at most max_template_points, evenly subsampled; the
/// whole region for every template, so that a small template cannot fit a
/// patch of a large region), started at the middle of the region's extent
/// on the table and, for a template whose footprint is wider than the
/// region, flush with each side of it as fit_template() does (a region cut
/// short by the image border, the stereo's blind columns or an occluder),
/// with template points the depth image could not show not counted against
/// a pose. The matches in template order; their likelihoods are the shape
/// histogram. Throws PerceptionError kEmptyCloud for fewer than 10 region
/// points, kImageSize for a mask not the cloud's size, kBadOption for bad options.
[[nodiscard]] std::vector<TemplateMatch> shape_matches(
    const TemplateMatcher& matcher, const ObjectRegion& region, const TableScene& scene,
    const PointCloud& cloud, const api::StereoRig& rig,
    const ObjectLocalisationOptions& options = {});

/// The shape histogram of an object given by its image mask (255 on its
/// pixels, the cloud's size: a labelled training view, a ground-truth
/// mask): shape_matches() of the region of its pixels with a point at least
/// min_height_m above `scene`'s table; the likelihoods in template order,
/// m, or empty when fewer than 10 such pixels. Throws PerceptionError
/// kImageSize for a mask not the cloud's size.
[[nodiscard]] std::vector<double> mask_shape_histogram(
    const TemplateMatcher& matcher, const api::ImageGray8& mask, const TableScene& scene,
    const PointCloud& cloud, const api::StereoRig& rig,
    const ObjectLocalisationOptions& options = {});

/// Localises the object `object` (its stored colour model; its template is
/// `template_index` of `matcher`) in one frame: `votes` is its CCH vote
/// matrix over the frame's left image (scanned with candidate_mask(), or
/// over the whole image), `scene` and `cloud` the frame's segmentation and
/// organised cloud, `region_models` describe_regions() of the frame (each
/// model's `label` what recognition made of its region, shape included:
/// empty or kUnknownLabel when not recognised; an `object` without a label
/// ignores them), `rig` the frame's rig. The winning region is, of the regions that may win
/// (max_colour_distance, floating_colour_distance; never one whose lowest
/// point is more than crop_margin_m above the template's top: the arm over
/// the scene, whose foot is hidden too, is not the object), the one holding the
/// strongest cell (a cell belongs to the region its window centre falls
/// in), or among those within vote_tie of it the one nearest in colour of
/// those not recognised as another object (a region labelled so loses the
/// tie: another object of the object's colour lies beside the object);
/// its template fit is redone over it joined with the regions that may win
/// and reach into the fitted footprint (an object cut in two), and
/// settled (settle_fit(): a fit slid along a merged region is found again,
/// one with as good a rival fit is kAmbiguous). The
/// result's doubt says whether the position can be trusted (settle_fit()'s,
/// then kOtherObject, then kRival; kNoRegion without a fit).
/// Throws PerceptionError kBadOption for an empty vote matrix,
/// options out of range, a bad template index or region_models not one per
/// region, kImageSize when the cloud and the region masks differ in size.
[[nodiscard]] ObjectLocation locate_object(const VoteMatrix& votes, const api::ObjectModel& object,
                                           const TableScene& scene,
                                           const std::vector<api::ObjectModel>& region_models,
                                           const PointCloud& cloud, const api::StereoRig& rig,
                                           const TemplateMatcher& matcher,
                                           std::size_t template_index,
                                           const ObjectLocalisationOptions& options = {});

}  // namespace pbd::perception
