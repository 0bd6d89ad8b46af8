#pragma once

// Simulated demonstrations: a performed task script (sim/devices) rendered
// with the stereo renderer (sim/stereo) into the frames and streams of a
// demonstration bundle (bundle/), and written as one.

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "pbd/api/camera.hpp"
#include "pbd/api/hand.hpp"
#include "pbd/api/image.hpp"
#include "pbd/bundle/bundle.hpp"
#include "pbd/sim/devices/task_script.hpp"
#include "pbd/sim/devices/tracker.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"

namespace pbd::sim {

/// How a performed task script is turned into frames.
struct DemonstrationRenderOptions {
  double fps = 5;   ///< stereo pairs per second
  int width = 280;  ///< image size, pixels
  int height = 200;
  /// Pose of the left camera in the table frame; nullopt: head_camera_pose().
  std::optional<Eigen::Isometry3d> camera_pose;
  CameraNoise noise{1.0, 1.03, -2};  ///< camera noise (sigma 1 grey level: keeps PNGs small)
  std::uint64_t noise_seed = 1;      ///< frame i uses noise_seed + i
  /// Rays per pixel along each axis for the colour images (RenderOptions::supersample).
  int supersample = 1;
  /// Also simulate the fingertip tracker on both hands, following the
  /// gloves' hand sensors and doing each scripted grasp (TrackerSimulator::follow)
  /// with the human grasp of Ekvall & Kragic Table I for its object.
  bool tracker = true;
  /// Tracker subject 0 of make_subjects(4, tracker_seed) (held out) and
  /// TrackerSimulator(tracker_seed + 1).
  std::uint64_t tracker_seed = 1;
  /// RenderOptions::texture_detail: 0.25 keeps frames about 4x smaller as PNG.
  double texture_detail = 0.25;
  std::string catalog_path;  ///< object catalogue; empty: api::default_object_catalog_path()
};

/// Renders the stereo pairs of a performed task script (TaskRecording):
/// objects at rest where the truth says, an object held by a hand moving
/// with it (its base kGripHeight below the hand sensor), and the
/// hand-and-arm occluder at each hand that is over the table. Frame i is at
/// device time i / fps, up to the glove streams' end. Immutable after
/// construction; render() may be called from several threads.
class DemonstrationRenderer {
 public:
  /// Throws api::InputError for fps <= 0, a bad image size, or a script
  /// object whose label is not in the catalogue.
  DemonstrationRenderer(const TaskRecording& recording,
                        const DemonstrationRenderOptions& options = {});
  ~DemonstrationRenderer();
  DemonstrationRenderer(DemonstrationRenderer&&) noexcept;
  DemonstrationRenderer& operator=(DemonstrationRenderer&&) noexcept;

  [[nodiscard]] std::size_t frame_count() const noexcept;
  /// Device stamp of frame `i`, s.
  [[nodiscard]] double frame_stamp(std::size_t i) const noexcept;
  /// The scene at device time `stamp_s` (objects in script order, then the occluder).
  [[nodiscard]] Scene scene_at(double stamp_s) const;
  /// Renders frame `i` into `out` (reusing its buffers).
  void render(std::size_t i, StereoFrame& out) const;
  /// The rig (head_stereo_rig of the options' size).
  [[nodiscard]] const api::StereoRig& rig() const noexcept;
  /// Manifest fields of this demonstration (devices, calibration,
  /// world_to_table, truth: the script's objects, object tracks, steps,
  /// gestures, tracker grasps and expected abstraction); `name` and `task` as given.
  [[nodiscard]] bundle::BundleInfo info(const std::string& name, const std::string& task) const;
  /// The recording's glove streams and, with DemonstrationRenderOptions::tracker, the tracker's.
  [[nodiscard]] bundle::BundleStreams streams() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The head pair moved back and up (left camera 0.75 m behind the table's
/// centre, 0.7 m above it, looking at (0, -0.05, 0)): the table setting's
/// start places at the front corners and its goal places all in view, at
/// 0.8-1.25 m.
[[nodiscard]] Eigen::Isometry3d wide_camera_pose();

/// Renders `recording` and writes it as a bundle at `dir`; returns the manifest.
bundle::BundleManifest write_demonstration_bundle(const std::filesystem::path& dir,
                                                  const TaskRecording& recording,
                                                  const std::string& name, const std::string& task,
                                                  const DemonstrationRenderOptions& options = {});

/// The human grasp a demonstrator uses for a catalogue object (Ekvall &
/// Kragic Table I: plate, rice and soda wrap, cup precision, orange sphere;
/// the pour's bottle a medium wrap and its cup, taken with a power grasp, a
/// large wrap). `gesture` is the glove gesture that takes it.
[[nodiscard]] api::HumanGrasp human_grasp_for(const std::string& label, api::Gesture gesture);

/// A simulated demonstration of a task ("pour" or "table"/"table_setting")
/// by held-out glove subject 0 of make_glove_subjects(4, seed) with
/// GloveSimulator(seed + 1) and the script drawn from seed + 2.
/// Throws api::InputError("task", ...) for another task name.
TaskRecording simulate_demonstration(const std::string& task, std::uint64_t seed);

}  // namespace pbd::sim
