#pragma once

// Demonstration bundles (docs/bundle.md): a directory, or the same tree in a
// .tar, holding one recorded demonstration — manifest.json (format version,
// device rates, stereo calibration, world-to-table pose, file lists and
// counts, optional truth), both hands' glove streams and the optional
// fingertip-tracker streams as CSV, and the rectified stereo pairs as PNG
// with an index of their device stamps. The writer takes frames and streams
// from whoever records them (sim/demonstration renders simulated ones); the reader checks every
// file and streams the frames one at a time. Every defect of a bundle is a
// BundleError naming the file and the field or line.
//
// Times are device stamps: seconds since the recording started, one clock
// for all streams. Glove and tracker samples are in the tracker's world
// frame; the calibration's poses are in the table frame.

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "pbd/api/camera.hpp"
#include "pbd/api/hand.hpp"
#include "pbd/api/image.hpp"

namespace pbd::bundle {

/// The manifest's "format" value.
inline constexpr const char* kBundleFormat = "pbd.bundle";
/// The one format_version this code reads and writes.
inline constexpr int kBundleFormatVersion = 1;
/// Values per glove CSV row: stamp_s, 18 joints, x, y, z, roll, pitch, yaw.
inline constexpr int kGloveCsvValues = 1 + api::kGloveJoints + 6;
/// Values per tracker CSV row: stamp_s, reference xyz, reference euler, 3 tips xyz.
inline constexpr int kTrackerCsvValues = 1 + 3 + 3 + 9;

/// A bundle is malformed, truncated, of an unknown version or unsafe to
/// unpack. what() is "<file>: <message>" (e.g. "manifest.json:
/// format_version 7 is not supported (1)", "glove_right.csv line 33: 17
/// values, expected 25"), with the file relative to the bundle root (or the
/// tar's path for an archive-level problem).
class BundleError : public std::runtime_error {
 public:
  /// @param file bundle-relative path of the offending file (with " line N" where it applies).
  /// @param field the offending field ("format_version", "devices.stereo_fps", "stamp_s", ...); may
  /// be empty.
  /// @param message what is wrong, naming the field and value.
  BundleError(std::string file, std::string field, const std::string& message);
  /// Bundle-relative path of the offending file, possibly with " line N".
  [[nodiscard]] const std::string& file() const noexcept { return file_; }
  /// The offending field; empty when the whole file is at fault.
  [[nodiscard]] const std::string& field() const noexcept { return field_; }

 private:
  std::string file_;
  std::string field_;
};

/// Device rates of a bundle (manifest "devices").
struct BundleDevices {
  double glove_rate_hz = 30;  ///< nominal glove rate (samples may drop), Hz
  std::optional<double>
      tracker_rate_hz;     ///< nominal tracker rate, Hz; nullopt when there is no tracker stream
  double stereo_fps = 5;   ///< stereo pairs per second
  int image_width = 280;   ///< pixels, both cameras
  int image_height = 200;  ///< pixels, both cameras
};

/// What manifest.json says, checked.
struct BundleManifest {
  std::string name;         ///< free text
  std::string task;         ///< "pour", "table_setting" or free text
  std::string created;      ///< ISO 8601 UTC time of writing
  std::string pbd_version;  ///< api::version() of the writer
  BundleDevices devices;
  api::StereoRig
      calibration;  ///< the rectified rig; table_from_left is the left camera in the table frame
  /// Tracker world frame to table frame (learning::RoughModelOptions::world_to_table).
  Eigen::Isometry3d world_to_table = Eigen::Isometry3d::Identity();
  std::array<std::size_t, 2> glove_samples{};  ///< [left, right] rows of the glove files
  std::array<std::size_t, 2>
      tracker_samples{};   ///< [left, right] rows of the tracker files (0, 0 when absent)
  std::size_t frames = 0;  ///< stereo pairs
  double duration_s = 0;   ///< last device stamp of any stream, s
  bool has_truth = false;  ///< the manifest has a "truth" member (simulated bundles)
  std::string json;        ///< the manifest text as read (what pbd-devices publishes on "start")
};

/// Everything of a bundle but its frames.
struct BundleStreams {
  std::array<std::vector<api::GloveSample>, 2> glove;  ///< [left, right], stamps non-decreasing
  /// [left, right]; absent when the bundle has no tracker stream.
  std::optional<std::array<std::vector<api::TrackerSample>, 2>> tracker;
};

/// Reads a bundle directory. The constructor reads and checks manifest.json,
/// the glove and tracker files (fully: they are small) and the frame index,
/// and that every indexed frame file exists; frames are decoded one at a
/// time by read_frame(). Immutable after construction: read_frame() may be
/// called from several threads with their own images.
class BundleReader {
 public:
  /// Throws BundleError naming the file and field for a missing or malformed
  /// manifest (unknown format or format_version, missing member, bad
  /// calibration, counts that disagree with the files), a bad CSV row (wrong
  /// number of values, not a number, stamps going back), a missing frame file.
  explicit BundleReader(const std::filesystem::path& dir);
  ~BundleReader();
  BundleReader(BundleReader&&) noexcept;
  BundleReader& operator=(BundleReader&&) noexcept;
  BundleReader(const BundleReader&) = delete;
  BundleReader& operator=(const BundleReader&) = delete;

  /// The bundle's root directory.
  [[nodiscard]] const std::filesystem::path& dir() const noexcept;
  [[nodiscard]] const BundleManifest& manifest() const noexcept;
  [[nodiscard]] const BundleStreams& streams() const noexcept;
  /// Number of stereo pairs.
  [[nodiscard]] std::size_t frame_count() const noexcept;
  /// Device stamp of pair `i` (< frame_count()), s.
  [[nodiscard]] double frame_stamp(std::size_t i) const;
  /// Bundle-relative paths of pair `i`'s left and right PNG.
  [[nodiscard]] std::string left_path(std::size_t i) const;
  [[nodiscard]] std::string right_path(std::size_t i) const;
  /// Decodes pair `i` into `left` and `right` (RGB, the manifest's size),
  /// reusing their buffers (no allocation once they have the size). Throws
  /// BundleError naming the file for a file gone missing, a truncated or
  /// corrupt PNG, or one of the wrong size; std::out_of_range for a bad `i`.
  void read_frame(std::size_t i, api::ImageRgb8& left, api::ImageRgb8& right) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The cheap check the gateway runs before accepting an upload: everything
/// BundleReader's constructor checks, plus the PNG signature and header
/// (size, 8-bit RGB) of every indexed frame; with `decode_frames`, each frame
/// is decoded in full too. Returns the manifest; throws BundleError.
BundleManifest validate_bundle(const std::filesystem::path& dir, bool decode_frames = false);

/// Unpacks the tar at `tar_path` (plain, or gzip/xz compressed) into
/// `dest_dir` (created; must not exist or be empty) and returns the bundle
/// root: `dest_dir` when manifest.json is at the archive's top, or its one
/// top-level directory holding manifest.json. Only regular files and
/// directories are accepted. Throws BundleError (file = the entry or the
/// tar) for an absolute path or a ".." component, a symlink, hard link,
/// device or other special entry, a total unpacked size over `max_bytes`,
/// a truncated or corrupt archive, or no manifest.json; what was unpacked is
/// removed again then. Does not validate the bundle (validate_bundle() does).
std::filesystem::path unpack_bundle_tar(const std::filesystem::path& tar_path,
                                        const std::filesystem::path& dest_dir,
                                        std::uint64_t max_bytes);

/// Writes the tree under `bundle_dir` to an uncompressed tar at `tar_path`
/// with manifest.json at the archive's top. Throws BundleError if a file
/// cannot be read or written.
void write_bundle_tar(const std::filesystem::path& bundle_dir,
                      const std::filesystem::path& tar_path);

/// What a writer is told about the bundle beyond its streams.
struct BundleInfo {
  std::string name;            ///< free text
  std::string task;            ///< "pour", "table_setting" or free text
  BundleDevices devices;       ///< rates and image size (must match the frames given)
  api::StereoRig calibration;  ///< rectified rig of the frames
  Eigen::Isometry3d world_to_table = Eigen::Isometry3d::Identity();
  std::string truth_json;  ///< a JSON value for "truth", or empty for none
};

/// Writes a bundle directory: frames one at a time, then the streams and the
/// manifest (written last, so that a bundle without one is visibly
/// incomplete). Not thread-safe.
class BundleWriter {
 public:
  /// Creates `dir` (it must not exist, or be empty). Throws BundleError if it
  /// cannot, api::InputError for a non-positive rate or image size.
  BundleWriter(const std::filesystem::path& dir, BundleInfo info);
  ~BundleWriter();
  BundleWriter(const BundleWriter&) = delete;
  BundleWriter& operator=(const BundleWriter&) = delete;

  /// Writes pair number frames-so-far as PNG. Throws api::InputError for an
  /// image that is not RGB of the declared size or a stamp before the last
  /// one, BundleError if a file cannot be written.
  void add_frame(double stamp_s, const api::ImageRgb8& left, const api::ImageRgb8& right);
  /// Writes the glove and tracker files and manifest.json. Throws
  /// api::InputError for stamps going back, BundleError for a write failure.
  /// Returns the manifest written.
  BundleManifest finish(const BundleStreams& streams);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The manifest.json text a BundleWriter writes for `info`, `streams` and
/// pairs at `frame_stamps` (what pbd-devices publishes for a live
/// simulation, which has no files). Throws api::InputError as
/// BundleWriter::finish() does.
[[nodiscard]] std::string bundle_manifest_json(const BundleInfo& info, const BundleStreams& streams,
                                               const std::vector<double>& frame_stamps);

/// What one playback step writes.
enum class PlaybackKind : std::uint8_t { kGlove = 0, kTracker = 1, kStereo = 2 };

/// One sample of a demonstration in the playback order.
struct PlaybackItem {
  double stamp_s = 0;  ///< device stamp, s
  PlaybackKind kind = PlaybackKind::kGlove;
  api::Hand hand = api::Hand::kLeft;  ///< glove and tracker: whose sample
  std::uint32_t index = 0;  ///< into streams.glove[hand], (*streams.tracker)[hand] or the frames
};

/// Every sample of `streams` and every pair at `frame_stamps`, in
/// device-time order; at equal stamps glove before tracker before stereo,
/// left before right (a stable merge: each stream keeps its own order).
[[nodiscard]] std::vector<PlaybackItem> playback_order(const BundleStreams& streams,
                                                       const std::vector<double>& frame_stamps);

}  // namespace pbd::bundle
