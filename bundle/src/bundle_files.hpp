#pragma once

// What the bundle reader (bundle_io.cpp) and writer (bundle_writer.cpp)
// share: the file names, the CSV headers, number and text output.

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "pbd/api/hand.hpp"
#include "pbd/bundle/bundle.hpp"

namespace pbd::bundle::files {

inline constexpr const char* kManifest = "manifest.json";
inline constexpr std::array<const char*, 2> kHandNames = {"left", "right"};

inline std::string glove_header() {
  std::string h = "stamp_s";
  for (int j = 0; j < api::kGloveJoints; ++j) h += ",j" + std::to_string(j);
  return h + ",x,y,z,roll,pitch,yaw";
}

inline std::string tracker_header() {
  return "stamp_s,ref_x,ref_y,ref_z,ref_phi,ref_theta,ref_gamma,thumb_x,thumb_y,thumb_z,index_x,"
         "index_y,index_z,"
         "little_x,little_y,little_z";
}

inline constexpr const char* kIndexHeader = "index,stamp_s";
inline void put(std::string& out, double v) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%.9g", v);
  out.append(buf, static_cast<std::size_t>(n));
}

inline void write_text(const std::filesystem::path& root, const std::string& rel,
                       const std::string& data) {
  std::ofstream f(root / rel, std::ios::binary | std::ios::trunc);
  f << data;
  f.close();
  if (!f) throw BundleError(rel, "", "cannot write (disk full or not writable)");
}

inline std::string frame_name(std::size_t i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06zu.png", i);
  return buf;
}

}  // namespace pbd::bundle::files
