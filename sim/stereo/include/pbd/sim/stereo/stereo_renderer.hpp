#pragma once

// A CPU ray-caster for the robot head's stereo pair (Ogawara et al. §5.1):
// left and right colour images of a Scene (stereo_scene.hpp) with camera
// noise, and for the left camera the ground-truth depth and per-pixel object
// labels, plus the objects' poses. Surfaces are Lambertian and textured with
// solid noise fixed to each object, so that both cameras see the same
// pattern and stereo matching has something to match. For a rectified rig
// (StereoRig::rectified) the images are the rectified pair.
//
// Primitive solids are intersected analytically inside their screen-space
// bounds (a ray-casting rasteriser), so a 280x200 pair renders in a few ms.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pbd/api/camera.hpp"
#include "pbd/api/image.hpp"
#include "pbd/api/objects.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::sim {

/// Label of pixels that see nothing (the grey backdrop).
inline constexpr std::uint16_t kNothingId = 0;
/// Label of the table top and sides.
inline constexpr std::uint16_t kTableId = 1;
/// Label of the floor.
inline constexpr std::uint16_t kFloorId = 2;
/// Label of the hand-and-arm occluder.
inline constexpr std::uint16_t kOccluderId = 3;
/// Label of the chessboard.
inline constexpr std::uint16_t kChessboardId = 4;
/// Label of Scene::objects[i] is kFirstObjectId + i.
inline constexpr std::uint16_t kFirstObjectId = 10;

/// Sensor noise of each camera.
struct CameraNoise {
  double sigma = 2.0;        ///< white noise per pixel and channel, sd, grey levels (0-255)
  double right_gain = 1.03;  ///< brightness of the right camera relative to the left
  double right_offset = -2;  ///< grey-level offset of the right camera
};

/// Renderer settings.
struct RenderOptions {
  CameraNoise noise;
  bool add_noise = true;  ///< false: noise-free images
  /// Rays per pixel along each axis for the colour images (1: one ray
  /// through the pixel centre; 3: 3x3 box-filtered, for calibration renders).
  /// Depth and labels always come from the ray through the pixel centre
  /// (odd values keep it a sample).
  int supersample = 1;
  /// Direction towards the light, table frame (normalised by the renderer).
  Eigen::Vector3d light = Eigen::Vector3d(0.3, -0.4, 1.0);
  double ambient = 0.35;     ///< fraction of light that is ambient
  bool right_truth = false;  ///< also fill StereoFrame::right_depth and right_ids
  /// Intersect each solid only inside its screen-space bounds (the fast
  /// path). false: every solid against every ray, the plain reference the
  /// tests and the benchmark compare with (same images, bit for bit).
  bool screen_bounds = true;
  int threads = 2;  ///< 2: the two cameras render on two threads; 1: on the caller's
  /// Weight of the fine (pixel-scale) component of the surface textures,
  /// 0-1: 1 as always; lower values keep the coarse pattern stereo matches
  /// on but let PNG frames compress several times better (bundles).
  double texture_detail = 1.0;
};

/// Pose of one object in a rendered frame.
struct ObjectPose {
  std::uint16_t id = 0;  ///< its label in StereoFrame::ids
  std::string name;      ///< catalogue name
  Eigen::Isometry3d table_from_object = Eigen::Isometry3d::Identity();  ///< pose in the table frame
};

/// One rendered stereo frame. Images are width x height of the rig.
struct StereoFrame {
  api::ImageRgb8 left;    ///< left colour image, RGB
  api::ImageRgb8 right;   ///< right colour image, RGB
  api::DepthImage depth;  ///< ground truth: left camera z of the surface seen, m; NaN for nothing
  api::LabelImage ids;    ///< ground truth: label of the surface each left pixel sees
  api::DepthImage right_depth;      ///< as depth, for the right camera (RenderOptions::right_truth)
  api::LabelImage right_ids;        ///< as ids, for the right camera (RenderOptions::right_truth)
  std::vector<ObjectPose> objects;  ///< Scene::objects in order, then the occluder (if any)
};

/// Renders scenes seen by one stereo rig. Immutable after construction;
/// render() may be called from several threads at once.
class StereoRenderer {
 public:
  /// Throws InputError if the rig's images are empty or its focal lengths
  /// are not positive, or the supersampling is not 1-7.
  StereoRenderer(api::StereoRig rig, api::ObjectCatalog catalog, const RenderOptions& options = {});
  ~StereoRenderer();
  StereoRenderer(StereoRenderer&&) noexcept;
  StereoRenderer& operator=(StereoRenderer&&) noexcept;
  StereoRenderer(const StereoRenderer&) = delete;
  StereoRenderer& operator=(const StereoRenderer&) = delete;

  /// Renders `scene`; the camera noise is drawn from `noise_seed`. Throws
  /// InputError if a placed object's model index is not in the catalogue.
  [[nodiscard]] StereoFrame render(const Scene& scene, std::uint64_t noise_seed = 0) const;
  /// As render(), into `out`, reusing its buffers (no allocation once sized).
  void render(const Scene& scene, std::uint64_t noise_seed, StereoFrame& out) const;

  [[nodiscard]] const api::StereoRig& rig() const noexcept;
  [[nodiscard]] const api::ObjectCatalog& catalog() const noexcept;
  [[nodiscard]] const RenderOptions& options() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::sim
