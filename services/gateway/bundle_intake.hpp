#pragma once

// Turns an uploaded demonstration bundle (a .tar on disk) into an unpacked,
// validated bundle directory with sim's bundle reader (sim/bundle.hpp).
// No DDS or HTTP header here.

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "pbd/api/result.hpp"

namespace pbd::gateway {

/// Why a bundle was refused (an HTTP 400 body: code "bad_bundle").
struct BundleProblem {
  std::string message;  ///< what is wrong, for a human
  std::string
      field;  ///< the part at fault: "manifest.version", "glove.csv", "frames/000012.png", ...
};

/// An unpacked, validated bundle.
struct AcceptedBundle {
  std::filesystem::path root;  ///< the bundle directory (holds manifest.json)
  nlohmann::json summary;  ///< name, task, duration_s, frames, glove/tracker samples, device rates
};

/// Unpacks `tar` (plain, gzip or xz) into `dir` (created; must not exist)
/// with bundle::unpack_bundle_tar, at most `max_unpacked_bytes` in all, and
/// checks it with bundle::validate_bundle. On failure `dir` is removed and the
/// problem returned (a bundle::BundleError's file and field). Throws only for
/// failures of the gateway's own disk (std::filesystem::filesystem_error).
api::Result<AcceptedBundle, BundleProblem> unpack_and_validate(const std::filesystem::path& tar,
                                                               const std::filesystem::path& dir,
                                                               std::uint64_t max_unpacked_bytes);

}  // namespace pbd::gateway
