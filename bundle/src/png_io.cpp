#include "png_io.hpp"

#include <png.h>

#include <array>
#include <csetjmp>
#include <cstdio>
#include <memory>

namespace pbd::bundle::png {

namespace {

struct FileCloser {
  void operator()(std::FILE* f) const noexcept { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

}  // namespace

std::string read_header(const std::filesystem::path& path, Header& out) {
  File f(std::fopen(path.c_str(), "rb"));
  if (!f) return "cannot open (missing or unreadable)";
  std::array<unsigned char, 33> b{};
  const std::size_t n = std::fread(b.data(), 1, b.size(), f.get());
  if (n < 8 || png_sig_cmp(b.data(), 0, 8) != 0) return "not a PNG (bad signature)";
  if (n < b.size()) return "truncated PNG (no IHDR chunk)";
  if (be32(b.data() + 8) != 13 || b[12] != 'I' || b[13] != 'H' || b[14] != 'D' || b[15] != 'R') {
    return "corrupt PNG (first chunk is not IHDR)";
  }
  out.width = static_cast<int>(be32(b.data() + 16));
  out.height = static_cast<int>(be32(b.data() + 20));
  out.bit_depth = b[24];
  out.colour_type = b[25];
  return "";
}

std::string read_rgb(const std::filesystem::path& path, api::ImageRgb8& out) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (png_image_begin_read_from_file(&image, path.c_str()) == 0) {
    return std::string("corrupt or truncated PNG (libpng: ") + image.message + ")";
  }
  image.format = PNG_FORMAT_RGB;
  const auto w = static_cast<int>(image.width);
  const auto h = static_cast<int>(image.height);
  if (out.width != w || out.height != h || out.channels != 3 ||
      out.data.size() != static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3) {
    out = api::ImageRgb8(w, h, 3);
  }
  if (png_image_finish_read(&image, nullptr, out.data.data(), 0, nullptr) == 0) {
    const std::string msg = image.message;
    png_image_free(&image);
    return "truncated or corrupt PNG (libpng: " + msg + ")";
  }
  // libpng's simplified reader only warns about a missing end: a PNG cut
  // short after its last image row still decodes, which is what we want.
  return "";
}

std::string write_rgb(const std::filesystem::path& path, const api::ImageRgb8& img) {
  if (img.channels != 3 || img.empty()) return "not an RGB image";
  File f(std::fopen(path.c_str(), "wb"));
  if (!f) return "cannot create file";
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  if (png == nullptr) return "libpng: out of memory";
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    return "libpng: out of memory";
  }
  if (setjmp(png_jmpbuf(png))) {  // NOLINT: libpng's error convention
    png_destroy_write_struct(&png, &info);
    return "libpng: write failed";
  }
  png_init_io(png, f.get());
  png_set_IHDR(png, info, static_cast<png_uint_32>(img.width), static_cast<png_uint_32>(img.height),
               8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 9);
  png_write_info(png, info);
  for (int v = 0; v < img.height; ++v) png_write_row(png, img.row(v));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  if (std::fflush(f.get()) != 0) return "write failed (disk full?)";
  return "";
}

}  // namespace pbd::bundle::png
