#pragma once

// PNG reading and writing for bundles (libpng, private to pbd::sim).

#include <filesystem>
#include <string>

#include "pbd/api/image.hpp"

namespace pbd::bundle::png {

/// Size and layout from a PNG's signature and IHDR chunk (no decoding).
struct Header {
  int width = 0;
  int height = 0;
  int bit_depth = 0;
  int colour_type = 0;  ///< 2: RGB
};

/// Reads the first 33 bytes of `path`. Returns an error text ("" on success)
/// for a missing file, a bad signature or a missing IHDR.
std::string read_header(const std::filesystem::path& path, Header& out);

/// Decodes `path` into `out` as 8-bit RGB, reusing its buffer. Returns an
/// error text ("" on success).
std::string read_rgb(const std::filesystem::path& path, api::ImageRgb8& out);

/// Writes `img` (RGB8) to `path` with zlib level 9 and adaptive filters.
/// Returns an error text ("" on success).
std::string write_rgb(const std::filesystem::path& path, const api::ImageRgb8& img);

}  // namespace pbd::bundle::png
