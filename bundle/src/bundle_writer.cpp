// Bundle writer (docs/bundle.md): frames as PNG, streams as CSV, the
// manifest last, so that a bundle without a manifest is an unfinished one.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <system_error>

#include <nlohmann/json.hpp>

#include "bundle_files.hpp"
#include "pbd/api/error.hpp"
#include "pbd/api/scene.hpp"
#include "pbd/api/version.hpp"
#include "pbd/bundle/bundle.hpp"
#include "png_io.hpp"

namespace pbd::bundle {

namespace fs = std::filesystem;
using namespace files;
using nlohmann::json;

struct BundleWriter::Impl {
  fs::path dir;
  BundleInfo info;
  std::size_t frames = 0;
  std::string index = std::string(kIndexHeader) + "\n";
  double last_stamp = 0;
};

BundleWriter::BundleWriter(const fs::path& dir, BundleInfo info) : impl_(std::make_unique<Impl>()) {
  const auto& d = info.devices;
  if (!(d.glove_rate_hz > 0) || !(d.stereo_fps > 0) ||
      (d.tracker_rate_hz && !(*d.tracker_rate_hz > 0))) {
    throw api::InputError("devices",
                          std::to_string(d.glove_rate_hz) + "/" + std::to_string(d.stereo_fps),
                          "rates must be positive");
  }
  if (d.image_width <= 0 || d.image_height <= 0) {
    throw api::InputError("devices.image_width",
                          std::to_string(d.image_width) + "x" + std::to_string(d.image_height),
                          "image size must be positive");
  }
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec))
    throw BundleError(dir.string(), "", "exists and is not empty");
  fs::create_directories(dir / "frames" / "left", ec);
  if (!ec) fs::create_directories(dir / "frames" / "right", ec);
  if (ec)
    throw BundleError(dir.string(), "", "cannot create the bundle directory: " + ec.message());
  impl_->dir = dir;
  impl_->info = std::move(info);
}

BundleWriter::~BundleWriter() = default;

void BundleWriter::add_frame(double stamp_s, const api::ImageRgb8& left,
                             const api::ImageRgb8& right) {
  Impl& m = *impl_;
  for (const auto* img : {&left, &right}) {
    if (img->channels != 3 || img->width != m.info.devices.image_width ||
        img->height != m.info.devices.image_height) {
      throw api::InputError("frame",
                            std::to_string(img->width) + "x" + std::to_string(img->height) + "x" +
                                std::to_string(img->channels),
                            "expected RGB " + std::to_string(m.info.devices.image_width) + "x" +
                                std::to_string(m.info.devices.image_height));
    }
  }
  if (!std::isfinite(stamp_s) || stamp_s < m.last_stamp) {
    throw api::InputError("stamp_s", std::to_string(stamp_s),
                          "frame stamps must be finite and non-decreasing");
  }
  const std::string name = frame_name(m.frames);
  for (int side = 0; side < 2; ++side) {
    const std::string rel = std::string("frames/") + (side == 0 ? "left/" : "right/") + name;
    const std::string err = png::write_rgb(m.dir / rel, side == 0 ? left : right);
    if (!err.empty()) throw BundleError(rel, "", err);
  }
  m.index += std::to_string(m.frames) + ",";
  put(m.index, stamp_s);
  m.index += "\n";
  m.last_stamp = stamp_s;
  ++m.frames;
}

namespace {

// The manifest of a bundle (files at the writer's fixed names); checks the
// streams' stamps.
json make_manifest(const BundleInfo& info, const BundleStreams& streams, std::size_t frames,
                   double last_frame_stamp) {
  double duration = last_frame_stamp;
  const auto check = [&](const auto& samples, const std::string& field) {
    double last = 0;
    for (const auto& s : samples) {
      if (!std::isfinite(s.stamp_s) || s.stamp_s < last) {
        throw api::InputError(field, std::to_string(s.stamp_s),
                              "stamps must be finite, >= 0 and non-decreasing");
      }
      last = s.stamp_s;
    }
    duration = std::max(duration, last);
  };
  json files, counts;
  for (std::size_t h = 0; h < 2; ++h) {
    check(streams.glove[h], "glove." + std::string(kHandNames[h]));
    files["glove"][kHandNames[h]] = std::string("glove_") + kHandNames[h] + ".csv";
    counts["glove"][kHandNames[h]] = streams.glove[h].size();
  }
  if (streams.tracker) {
    if (!info.devices.tracker_rate_hz)
      throw api::InputError("devices.tracker_rate_hz", "", "a tracker stream needs its rate");
    for (std::size_t h = 0; h < 2; ++h) {
      check((*streams.tracker)[h], "tracker." + std::string(kHandNames[h]));
      files["tracker"][kHandNames[h]] = std::string("tracker_") + kHandNames[h] + ".csv";
      counts["tracker"][kHandNames[h]] = (*streams.tracker)[h].size();
    }
  } else if (info.devices.tracker_rate_hz) {
    throw api::InputError("devices.tracker_rate_hz", std::to_string(*info.devices.tracker_rate_hz),
                          "given, but there is no tracker stream");
  }
  files["frames"] = {
      {"index", "frames/index.csv"}, {"left", "frames/left"}, {"right", "frames/right"}};
  counts["frames"] = frames;

  char created[32];
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  std::strftime(created, sizeof created, "%Y-%m-%dT%H:%M:%SZ", &tm);
  json j;
  j["format"] = kBundleFormat;
  j["format_version"] = kBundleFormatVersion;
  j["name"] = info.name;
  j["task"] = info.task;
  j["created"] = created;
  j["pbd_version"] = api::kVersion;
  const auto& d = info.devices;
  j["devices"] = {{"glove_rate_hz", d.glove_rate_hz},
                  {"stereo_fps", d.stereo_fps},
                  {"image_width", d.image_width},
                  {"image_height", d.image_height}};
  if (d.tracker_rate_hz) j["devices"]["tracker_rate_hz"] = *d.tracker_rate_hz;
  j["calibration"] = api::to_json(info.calibration);
  j["world_to_table"] = api::to_json(info.world_to_table);
  j["files"] = files;
  j["counts"] = counts;
  j["duration_s"] = duration;
  if (!info.truth_json.empty()) j["truth"] = json::parse(info.truth_json);
  return j;
}

}  // namespace

std::string bundle_manifest_json(const BundleInfo& info, const BundleStreams& streams,
                                 const std::vector<double>& frame_stamps) {
  return make_manifest(info, streams, frame_stamps.size(),
                       frame_stamps.empty() ? 0.0 : frame_stamps.back())
             .dump(2) +
         "\n";
}

BundleManifest BundleWriter::finish(const BundleStreams& streams) {
  Impl& m = *impl_;
  const json j =
      make_manifest(m.info, streams, m.frames, m.last_stamp);  // checks the streams first
  for (std::size_t h = 0; h < 2; ++h) {
    std::string out = glove_header() + "\n";
    for (const auto& s : streams.glove[h]) {
      put(out, s.stamp_s);
      for (int k = 0; k < api::kGloveJoints; ++k) out += ',', put(out, s.joints[k]);
      for (int k = 0; k < 3; ++k) out += ',', put(out, s.position[k]);
      for (int k = 0; k < 3; ++k) out += ',', put(out, s.euler[k]);
      out += '\n';
    }
    write_text(m.dir, std::string("glove_") + kHandNames[h] + ".csv", out);
  }
  if (streams.tracker) {
    for (std::size_t h = 0; h < 2; ++h) {
      std::string out = tracker_header() + "\n";
      for (const auto& s : (*streams.tracker)[h]) {
        put(out, s.stamp_s);
        for (int k = 0; k < 3; ++k) out += ',', put(out, s.reference_position[k]);
        for (int k = 0; k < 3; ++k) out += ',', put(out, s.reference_euler[k]);
        for (const auto& t : s.tips)
          for (int k = 0; k < 3; ++k) out += ',', put(out, t[k]);
        out += '\n';
      }
      write_text(m.dir, std::string("tracker_") + kHandNames[h] + ".csv", out);
    }
  }
  write_text(m.dir, "frames/index.csv", m.index);
  write_text(m.dir, kManifest, j.dump(2) + "\n");
  return BundleReader(m.dir).manifest();
}

}  // namespace pbd::bundle
