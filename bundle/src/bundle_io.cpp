// Bundle reader and validator (docs/bundle.md); bundle_writer.cpp writes them.

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <system_error>

#include <nlohmann/json.hpp>

#include "bundle_files.hpp"
#include "pbd/api/error.hpp"
#include "pbd/api/json_reader.hpp"
#include "pbd/api/scene.hpp"
#include "pbd/bundle/bundle.hpp"
#include "png_io.hpp"

namespace pbd::bundle {

namespace fs = std::filesystem;
using api::JsonReader;
using namespace files;
using nlohmann::json;

BundleError::BundleError(std::string file, std::string field, const std::string& message)
    : std::runtime_error(file + ": " + message), file_(std::move(file)), field_(std::move(field)) {}

namespace {

std::string read_text(const fs::path& root, const std::string& rel) {
  std::ifstream in(root / rel, std::ios::binary);
  if (!in) throw BundleError(rel, "", "missing or unreadable");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A bundle-relative path from the manifest: relative, no "..", no empty parts.
std::string safe_rel(const JsonReader& v) {
  const std::string s = v.string();
  const fs::path p(s);
  bool ok = !s.empty() && p.is_relative();
  for (const auto& part : p) ok = ok && part != ".." && part != "." && !part.empty();
  if (!ok) {
    throw BundleError(kManifest, v.path(),
                      v.path() + " '" + s + "' is not a plain relative path inside the bundle");
  }
  return s;
}

// Splits `data` into rows of doubles; checks the header line and the number
// of values per row; calls row(line_no, values).
template <class F>
void parse_csv(const std::string& file, const std::string& data, const std::string& header,
               int values, F&& row) {
  std::vector<double> vals(static_cast<std::size_t>(values));
  std::size_t pos = 0;
  int line_no = 0;
  while (pos < data.size()) {
    std::size_t end = data.find('\n', pos);
    const bool last_without_newline = end == std::string::npos;
    if (last_without_newline) end = data.size();
    std::string_view line(data.data() + pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::string where = file + " line " + std::to_string(line_no);
    if (line_no == 1) {
      if (line != header)
        throw BundleError(where, "header",
                          "header is '" + std::string(line) + "', expected '" + header + "'");
      continue;
    }
    if (line.empty()) {
      if (pos >= data.size()) break;  // trailing newline
      throw BundleError(where, "", "empty line");
    }
    if (last_without_newline)
      throw BundleError(where, "", "truncated file (last line has no newline)");
    int n = 0;
    std::size_t p = 0;
    for (;;) {
      const std::size_t comma = line.find(',', p);
      const std::string_view cell =
          line.substr(p, comma == std::string_view::npos ? std::string_view::npos : comma - p);
      if (n < values) {
        double d = 0;
        const auto r = std::from_chars(cell.data(), cell.data() + cell.size(), d);
        if (r.ec != std::errc() || r.ptr != cell.data() + cell.size() || !std::isfinite(d)) {
          throw BundleError(where, "value " + std::to_string(n + 1),
                            "value " + std::to_string(n + 1) + " '" + std::string(cell) +
                                "' is not a finite number");
        }
        vals[static_cast<std::size_t>(n)] = d;
      }
      ++n;
      if (comma == std::string_view::npos) break;
      p = comma + 1;
    }
    if (n != values) {
      throw BundleError(where, "",
                        std::to_string(n) + " values, expected " + std::to_string(values));
    }
    row(where, vals);
  }
}

void check_stamp(const std::string& where, double stamp, double& last) {
  if (stamp < 0 || stamp < last) {
    throw BundleError(where, "stamp_s",
                      "stamp_s " + std::to_string(stamp) + " goes back in time (previous " +
                          std::to_string(last) + ")");
  }
  last = stamp;
}

std::vector<api::GloveSample> read_glove(const fs::path& root, const std::string& rel) {
  std::vector<api::GloveSample> out;
  double last = 0;
  parse_csv(rel, read_text(root, rel), glove_header(), kGloveCsvValues,
            [&](const std::string& where, const std::vector<double>& v) {
              api::GloveSample s;
              s.stamp_s = v[0];
              check_stamp(where, s.stamp_s, last);
              for (int j = 0; j < api::kGloveJoints; ++j)
                s.joints[j] = v[static_cast<std::size_t>(1 + j)];
              const std::size_t o = 1 + api::kGloveJoints;
              s.position = {v[o], v[o + 1], v[o + 2]};
              s.euler = {v[o + 3], v[o + 4], v[o + 5]};
              out.push_back(s);
            });
  return out;
}

std::vector<api::TrackerSample> read_tracker(const fs::path& root, const std::string& rel) {
  std::vector<api::TrackerSample> out;
  double last = 0;
  parse_csv(rel, read_text(root, rel), tracker_header(), kTrackerCsvValues,
            [&](const std::string& where, const std::vector<double>& v) {
              api::TrackerSample s;
              s.stamp_s = v[0];
              check_stamp(where, s.stamp_s, last);
              s.reference_position = {v[1], v[2], v[3]};
              s.reference_euler = {v[4], v[5], v[6]};
              for (std::size_t t = 0; t < 3; ++t)
                s.tips[t] = {v[7 + 3 * t], v[8 + 3 * t], v[9 + 3 * t]};
              out.push_back(s);
            });
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------

struct BundleReader::Impl {
  fs::path dir;
  BundleManifest manifest;
  BundleStreams streams;
  std::vector<double> stamps;
  std::string left_dir;
  std::string right_dir;
};

namespace {

// The manifest's defects the JSON reader finds, as BundleErrors naming the
// same field. A missing member reads "<field> is missing", as the bundle's
// other messages are worded (docs/bundle.md).
BundleError manifest_error(const api::InputError& e) {
  return {kManifest, e.field(),
          e.reason() == JsonReader::kMissing ? e.field() + " is missing" : e.what()};
}

// Format, version, names, devices, calibration and duration.
void read_header(const JsonReader& in, BundleManifest& mf) {
  in.object();
  const std::string format = in.at("format").string();
  if (format != kBundleFormat) {
    throw BundleError(kManifest, "format",
                      "format '" + format + "' is not '" + kBundleFormat + "'");
  }
  const int version = in.at("format_version").integer();
  if (version != kBundleFormatVersion) {
    throw BundleError(kManifest, "format_version",
                      "format_version " + std::to_string(version) + " is not supported (" +
                          std::to_string(kBundleFormatVersion) + ")");
  }
  mf.name = in.at("name").string();
  mf.task = in.at("task").string();
  mf.created = in.at("created").string();
  mf.pbd_version = in.at("pbd_version").string();
  const JsonReader dev = in.at("devices");
  mf.devices.glove_rate_hz = dev.at("glove_rate_hz").number(1e-3, 1e5);
  if (const auto t = dev.find("tracker_rate_hz")) mf.devices.tracker_rate_hz = t->number(1e-3, 1e5);
  mf.devices.stereo_fps = dev.at("stereo_fps").number(1e-3, 1e4);
  mf.devices.image_width = dev.at("image_width").integer(1, 16384);
  mf.devices.image_height = dev.at("image_height").integer(1, 16384);
  mf.calibration = api::stereo_rig_from_json(in.at("calibration").raw(), "calibration");
  mf.world_to_table = api::pose_from_json(in.at("world_to_table").raw(), "world_to_table");
  if (mf.calibration.left.width != mf.devices.image_width ||
      mf.calibration.left.height != mf.devices.image_height) {
    throw BundleError(kManifest, "calibration.left.width",
                      "calibration image size " + std::to_string(mf.calibration.left.width) + "x" +
                          std::to_string(mf.calibration.left.height) +
                          " differs from devices.image_width/height " +
                          std::to_string(mf.devices.image_width) + "x" +
                          std::to_string(mf.devices.image_height));
  }
  mf.duration_s = in.at("duration_s").number(0, 1e7);
  mf.has_truth = in.has("truth");
}

// Where the manifest says the streams are, bundle-relative.
struct StreamFiles {
  std::array<std::string, 2> glove;
  std::optional<std::array<std::string, 2>> tracker;
  std::string index, left, right;
};

// The files and the counts the manifest gives for them.
StreamFiles read_files(const JsonReader& in, BundleManifest& mf) {
  StreamFiles out;
  const JsonReader files = in.at("files");
  const JsonReader counts = in.at("counts");
  for (std::size_t h = 0; h < 2; ++h) {
    out.glove[h] = safe_rel(files.at("glove").at(kHandNames[h]));
    mf.glove_samples[h] = counts.at("glove").at(kHandNames[h]).unsigned_integer();
  }
  if (const auto tf = files.find("tracker")) {
    if (!mf.devices.tracker_rate_hz)
      throw BundleError(kManifest, "devices.tracker_rate_hz",
                        "devices.tracker_rate_hz is missing but files.tracker is given");
    out.tracker.emplace();
    for (std::size_t h = 0; h < 2; ++h) {
      (*out.tracker)[h] = safe_rel(tf->at(kHandNames[h]));
      mf.tracker_samples[h] = counts.at("tracker").at(kHandNames[h]).unsigned_integer();
    }
  } else if (mf.devices.tracker_rate_hz) {
    throw BundleError(kManifest, "files.tracker",
                      "files.tracker is missing but devices.tracker_rate_hz is given");
  }
  const JsonReader frames = files.at("frames");
  out.index = safe_rel(frames.at("index"));
  out.left = safe_rel(frames.at("left"));
  out.right = safe_rel(frames.at("right"));
  mf.frames = counts.at("frames").unsigned_integer();
  return out;
}

// A stream file's rows against the manifest's count of them.
void check_count(const std::string& field, std::size_t said, const std::string& rel,
                 std::size_t rows) {
  if (said != rows) {
    throw BundleError(kManifest, field,
                      field + " " + std::to_string(said) + " but " + rel + " has " +
                          std::to_string(rows) + " samples");
  }
}

}  // namespace

BundleReader::BundleReader(const fs::path& dir) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.dir = dir;
  if (!fs::is_directory(dir))
    throw BundleError(dir.string(), "", "not a bundle directory (missing or not a directory)");
  const std::string text_manifest = read_text(dir, kManifest);
  json j;
  try {
    j = json::parse(text_manifest);
  } catch (const json::parse_error& e) {
    throw BundleError(kManifest, "", std::string("malformed JSON (") + e.what() + ")");
  }
  BundleManifest& mf = m.manifest;
  mf.json = text_manifest;
  StreamFiles files;
  try {
    read_header(JsonReader(j), mf);
    files = read_files(JsonReader(j), mf);
  } catch (const api::InputError& e) {
    throw manifest_error(e);
  }
  for (std::size_t h = 0; h < 2; ++h) {
    m.streams.glove[h] = read_glove(dir, files.glove[h]);
    check_count(std::string("counts.glove.") + kHandNames[h], mf.glove_samples[h], files.glove[h],
                m.streams.glove[h].size());
  }
  if (files.tracker) {
    m.streams.tracker.emplace();
    for (std::size_t h = 0; h < 2; ++h) {
      (*m.streams.tracker)[h] = read_tracker(dir, (*files.tracker)[h]);
      check_count(std::string("counts.tracker.") + kHandNames[h], mf.tracker_samples[h],
                  (*files.tracker)[h], (*m.streams.tracker)[h].size());
    }
  }
  m.left_dir = files.left;
  m.right_dir = files.right;
  const std::string& index_rel = files.index;
  double last = 0;
  parse_csv(index_rel, read_text(dir, index_rel), kIndexHeader, 2,
            [&](const std::string& where, const std::vector<double>& v) {
              if (v[0] != static_cast<double>(m.stamps.size())) {
                throw BundleError(where, "index",
                                  "index " + std::to_string(v[0]) + ", expected " +
                                      std::to_string(m.stamps.size()));
              }
              check_stamp(where, v[1], last);
              m.stamps.push_back(v[1]);
            });
  double last_stamp = m.stamps.empty() ? 0.0 : m.stamps.back();
  for (const auto& g : m.streams.glove)
    last_stamp = std::max(last_stamp, g.empty() ? 0.0 : g.back().stamp_s);
  if (m.streams.tracker) {
    for (const auto& t : *m.streams.tracker)
      last_stamp = std::max(last_stamp, t.empty() ? 0.0 : t.back().stamp_s);
  }
  if (mf.duration_s + 1e-6 < last_stamp) {
    throw BundleError(kManifest, "duration_s",
                      "duration_s " + std::to_string(mf.duration_s) +
                          " is before the last sample's stamp " + std::to_string(last_stamp));
  }
  if (m.stamps.size() != mf.frames) {
    throw BundleError(kManifest, "counts.frames",
                      "counts.frames " + std::to_string(mf.frames) + " but " + index_rel +
                          " lists " + std::to_string(m.stamps.size()) + " frames");
  }
  for (std::size_t i = 0; i < m.stamps.size(); ++i) {
    for (const std::string& rel : {left_path(i), right_path(i)}) {
      std::error_code ec;
      if (!fs::is_regular_file(dir / rel, ec))
        throw BundleError(rel, "", "missing frame (listed in " + index_rel + ")");
    }
  }
}

BundleReader::~BundleReader() = default;
BundleReader::BundleReader(BundleReader&&) noexcept = default;
BundleReader& BundleReader::operator=(BundleReader&&) noexcept = default;

const fs::path& BundleReader::dir() const noexcept { return impl_->dir; }
const BundleManifest& BundleReader::manifest() const noexcept { return impl_->manifest; }
const BundleStreams& BundleReader::streams() const noexcept { return impl_->streams; }
std::size_t BundleReader::frame_count() const noexcept { return impl_->stamps.size(); }
double BundleReader::frame_stamp(std::size_t i) const { return impl_->stamps.at(i); }
std::string BundleReader::left_path(std::size_t i) const {
  return impl_->left_dir + "/" + frame_name(i);
}
std::string BundleReader::right_path(std::size_t i) const {
  return impl_->right_dir + "/" + frame_name(i);
}

void BundleReader::read_frame(std::size_t i, api::ImageRgb8& left, api::ImageRgb8& right) const {
  if (i >= impl_->stamps.size())
    throw std::out_of_range("frame " + std::to_string(i) + " of " +
                            std::to_string(impl_->stamps.size()));
  const int w = impl_->manifest.devices.image_width;
  const int h = impl_->manifest.devices.image_height;
  char name[32];
  std::snprintf(name, sizeof name, "%06zu.png", i);
  // Paths are built in a fixed buffer: no allocation per frame.
  for (int side = 0; side < 2; ++side) {
    const std::string& d = side == 0 ? impl_->left_dir : impl_->right_dir;
    api::ImageRgb8& img = side == 0 ? left : right;
    char path[4096];
    std::snprintf(path, sizeof path, "%s/%s/%s", impl_->dir.c_str(), d.c_str(), name);
    const std::string err = png::read_rgb(path, img);
    if (!err.empty()) throw BundleError(d + "/" + name, "", err);
    if (img.width != w || img.height != h) {
      throw BundleError(d + "/" + name, "",
                        "image is " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                            ", manifest says " + std::to_string(w) + "x" + std::to_string(h));
    }
  }
}

BundleManifest validate_bundle(const fs::path& dir, bool decode_frames) {
  const BundleReader r(dir);
  const auto& mf = r.manifest();
  api::ImageRgb8 left, right;
  for (std::size_t i = 0; i < r.frame_count(); ++i) {
    if (decode_frames) {
      r.read_frame(i, left, right);
      continue;
    }
    for (const std::string& rel : {r.left_path(i), r.right_path(i)}) {
      png::Header h;
      const std::string err = png::read_header(dir / rel, h);
      if (!err.empty()) throw BundleError(rel, "", err);
      if (h.width != mf.devices.image_width || h.height != mf.devices.image_height) {
        throw BundleError(rel, "",
                          "image is " + std::to_string(h.width) + "x" + std::to_string(h.height) +
                              ", manifest says " + std::to_string(mf.devices.image_width) + "x" +
                              std::to_string(mf.devices.image_height));
      }
      if (h.bit_depth != 8 || h.colour_type != 2) {
        throw BundleError(rel, "",
                          "PNG is not 8-bit RGB (bit depth " + std::to_string(h.bit_depth) +
                              ", colour type " + std::to_string(h.colour_type) + ")");
      }
    }
  }
  return mf;
}

std::vector<PlaybackItem> playback_order(const BundleStreams& streams,
                                         const std::vector<double>& frame_stamps) {
  std::vector<PlaybackItem> out;
  const auto add = [&](const auto& samples, PlaybackKind kind, api::Hand hand) {
    for (std::size_t i = 0; i < samples.size(); ++i) {
      out.push_back({samples[i].stamp_s, kind, hand, static_cast<std::uint32_t>(i)});
    }
  };
  add(streams.glove[0], PlaybackKind::kGlove, api::Hand::kLeft);
  add(streams.glove[1], PlaybackKind::kGlove, api::Hand::kRight);
  if (streams.tracker) {
    add((*streams.tracker)[0], PlaybackKind::kTracker, api::Hand::kLeft);
    add((*streams.tracker)[1], PlaybackKind::kTracker, api::Hand::kRight);
  }
  for (std::size_t i = 0; i < frame_stamps.size(); ++i) {
    out.push_back(
        {frame_stamps[i], PlaybackKind::kStereo, api::Hand::kLeft, static_cast<std::uint32_t>(i)});
  }
  // Stable: at equal stamps the order of insertion above (glove, tracker,
  // stereo; left, right; each stream in its own order) is kept.
  std::stable_sort(out.begin(), out.end(), [](const PlaybackItem& a, const PlaybackItem& b) {
    return a.stamp_s < b.stamp_s;
  });
  return out;
}

}  // namespace pbd::bundle
