// Bundle archives (libarchive, private to pbd::sim): safe unpacking of an
// uploaded .tar and writing one.

#include <archive.h>
#include <archive_entry.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <fstream>
#include <memory>
#include <system_error>

#include "pbd/bundle/bundle.hpp"

namespace pbd::bundle {

namespace fs = std::filesystem;

namespace {

struct ReadArchive {
  archive* a = archive_read_new();
  ~ReadArchive() { archive_read_free(a); }
};
struct WriteArchive {
  archive* a = archive_write_new();
  ~WriteArchive() { archive_write_free(a); }
};

struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

// Removes what an unpack created unless dismissed.
struct Cleanup {
  fs::path dir;
  bool created_dir = false;
  bool active = true;
  ~Cleanup() {
    if (!active) return;
    std::error_code ec;
    if (created_dir) {
      fs::remove_all(dir, ec);
    } else {
      for (const auto& e : fs::directory_iterator(dir, ec)) fs::remove_all(e.path(), ec);
    }
  }
};

// The entry's path as a safe relative path ("" for the archive root "./").
std::string checked_entry_path(const std::string& tar, const char* raw) {
  if (raw == nullptr) throw BundleError(tar, "path", "entry without a path");
  std::string name(raw);
  const fs::path p(name);
  if (p.is_absolute()) throw BundleError(name, "path", "absolute path in the archive (refused)");
  fs::path clean;
  for (const auto& part : p) {
    if (part == "..")
      throw BundleError(name, "path",
                        "path with '..' in the archive (refused: it could escape the bundle)");
    if (part == "." || part.empty()) continue;
    clean /= part;
  }
  return clean.string();
}

}  // namespace

fs::path unpack_bundle_tar(const fs::path& tar_path, const fs::path& dest_dir,
                           std::uint64_t max_bytes) {
  const std::string tar = tar_path.string();
  std::error_code ec;
  if (!fs::is_regular_file(tar_path, ec))
    throw BundleError(tar, "", "missing or not a regular file");
  Cleanup cleanup{dest_dir};
  if (fs::exists(dest_dir, ec)) {
    if (!fs::is_directory(dest_dir, ec) || !fs::is_empty(dest_dir, ec)) {
      cleanup.active = false;
      throw BundleError(dest_dir.string(), "", "destination exists and is not an empty directory");
    }
  } else {
    if (!fs::create_directories(dest_dir, ec)) {
      cleanup.active = false;
      throw BundleError(dest_dir.string(), "", "cannot create the destination: " + ec.message());
    }
    cleanup.created_dir = true;
  }
  ReadArchive r;
  archive_read_support_format_tar(r.a);
  archive_read_support_filter_gzip(r.a);
  archive_read_support_filter_xz(r.a);
  archive_read_support_filter_none(r.a);
  if (archive_read_open_filename(r.a, tar.c_str(), 64 * 1024) != ARCHIVE_OK) {
    throw BundleError(tar, "",
                      std::string("not a tar archive (") + archive_error_string(r.a) + ")");
  }
  std::uint64_t total = 0;
  std::array<char, 64 * 1024> buf{};
  for (;;) {
    archive_entry* e = nullptr;
    const int rc = archive_read_next_header(r.a, &e);
    if (rc == ARCHIVE_EOF) break;
    if (rc != ARCHIVE_OK && rc != ARCHIVE_WARN) {
      throw BundleError(
          tar, "", std::string("truncated or corrupt archive (") + archive_error_string(r.a) + ")");
    }
    const std::string rel = checked_entry_path(tar, archive_entry_pathname(e));
    const char* raw = archive_entry_pathname(e);
    if (archive_entry_hardlink(e) != nullptr)
      throw BundleError(raw, "type", "hard link in the archive (refused)");
    const mode_t type = archive_entry_filetype(e);
    if (type == AE_IFLNK) throw BundleError(raw, "type", "symbolic link in the archive (refused)");
    if (type != AE_IFREG && type != AE_IFDIR)
      throw BundleError(raw, "type", "special file in the archive (refused)");
    if (rel.empty()) continue;
    const fs::path target = dest_dir / rel;
    if (type == AE_IFDIR) {
      fs::create_directories(target, ec);
      if (ec) throw BundleError(raw, "", "cannot create directory: " + ec.message());
      continue;
    }
    const la_int64_t declared = archive_entry_size_is_set(e) ? archive_entry_size(e) : 0;
    if (declared < 0 || total + static_cast<std::uint64_t>(declared) > max_bytes) {
      throw BundleError(tar, "size",
                        "archive unpacks to more than the limit of " + std::to_string(max_bytes) +
                            " bytes (at " + std::string(raw) + ")");
    }
    fs::create_directories(target.parent_path(), ec);
    if (ec) throw BundleError(raw, "", "cannot create directory: " + ec.message());
    // Every directory on the way was made by us (no links are ever
    // unpacked), and O_NOFOLLOW | O_EXCL refuse anything already there.
    Fd out{::open(target.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644)};
    if (out.fd < 0)
      throw BundleError(raw, "",
                        "cannot create file (duplicate entry?): " +
                            std::error_code(errno, std::generic_category()).message());
    for (;;) {
      const la_ssize_t n = archive_read_data(r.a, buf.data(), buf.size());
      if (n == 0) break;
      if (n < 0)
        throw BundleError(
            raw, "",
            std::string("truncated or corrupt archive (") + archive_error_string(r.a) + ")");
      total += static_cast<std::uint64_t>(n);
      if (total > max_bytes) {
        throw BundleError(
            tar, "size",
            "archive unpacks to more than the limit of " + std::to_string(max_bytes) + " bytes");
      }
      const char* p = buf.data();
      la_ssize_t left = n;
      while (left > 0) {
        const ssize_t w = ::write(out.fd, p, static_cast<std::size_t>(left));
        if (w < 0) {
          if (errno == EINTR) continue;
          throw BundleError(raw, "", "cannot write (disk full?)");
        }
        p += w;
        left -= w;
      }
    }
  }
  fs::path root = dest_dir;
  if (!fs::exists(dest_dir / "manifest.json", ec)) {
    std::vector<fs::path> tops;
    for (const auto& d : fs::directory_iterator(dest_dir, ec)) tops.push_back(d.path());
    if (tops.size() == 1 && fs::is_directory(tops[0], ec) &&
        fs::exists(tops[0] / "manifest.json", ec)) {
      root = tops[0];
    } else {
      throw BundleError(tar, "manifest.json",
                        "no manifest.json at the archive's top or in its one top-level directory");
    }
  }
  cleanup.active = false;
  return root;
}

void write_bundle_tar(const fs::path& bundle_dir, const fs::path& tar_path) {
  std::error_code ec;
  if (!fs::is_directory(bundle_dir, ec))
    throw BundleError(bundle_dir.string(), "", "not a directory");
  std::vector<fs::path> files;
  for (auto it = fs::recursive_directory_iterator(bundle_dir, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (it->is_regular_file()) files.push_back(fs::relative(it->path(), bundle_dir));
  }
  if (ec) throw BundleError(bundle_dir.string(), "", "cannot list: " + ec.message());
  // manifest.json first, then the rest in a stable order.
  std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
    const bool am = a == "manifest.json", bm = b == "manifest.json";
    return am != bm ? am : a < b;
  });
  WriteArchive w;
  archive_write_set_format_pax_restricted(w.a);
  archive_write_add_filter_none(w.a);
  if (archive_write_open_filename(w.a, tar_path.c_str()) != ARCHIVE_OK) {
    throw BundleError(tar_path.string(), "",
                      std::string("cannot create (") + archive_error_string(w.a) + ")");
  }
  std::vector<char> data;
  for (const auto& rel : files) {
    std::ifstream in(bundle_dir / rel, std::ios::binary);
    data.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (!in.good() && !in.eof()) throw BundleError(rel.string(), "", "cannot read");
    std::unique_ptr<archive_entry, void (*)(archive_entry*)> e(archive_entry_new(),
                                                               &archive_entry_free);
    archive_entry_set_pathname(e.get(), rel.c_str());
    archive_entry_set_size(e.get(), static_cast<la_int64_t>(data.size()));
    archive_entry_set_filetype(e.get(), AE_IFREG);
    archive_entry_set_perm(e.get(), 0644);
    if (archive_write_header(w.a, e.get()) != ARCHIVE_OK ||
        archive_write_data(w.a, data.data(), data.size()) != static_cast<la_ssize_t>(data.size())) {
      throw BundleError(tar_path.string(), "",
                        std::string("write failed (") + archive_error_string(w.a) + ")");
    }
  }
  if (archive_write_close(w.a) != ARCHIVE_OK) {
    throw BundleError(tar_path.string(), "",
                      std::string("write failed (") + archive_error_string(w.a) + ")");
  }
}

}  // namespace pbd::bundle
