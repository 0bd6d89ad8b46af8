#include "bundle_intake.hpp"

#include "pbd/bundle/bundle.hpp"

namespace pbd::gateway {

api::Result<AcceptedBundle, BundleProblem> unpack_and_validate(const std::filesystem::path& tar,
                                                               const std::filesystem::path& dir,
                                                               std::uint64_t max_unpacked_bytes) {
  using R = api::Result<AcceptedBundle, BundleProblem>;
  try {
    const auto root = bundle::unpack_bundle_tar(tar, dir, max_unpacked_bytes);
    const bundle::BundleManifest m = bundle::validate_bundle(root);
    nlohmann::json summary = {
        {"name", m.name},
        {"task", m.task},
        {"format_version", bundle::kBundleFormatVersion},
        {"duration_s", m.duration_s},
        {"frames", m.frames},
        {"glove_samples", {m.glove_samples[0], m.glove_samples[1]}},
        {"tracker_samples", {m.tracker_samples[0], m.tracker_samples[1]}},
        {"glove_rate_hz", m.devices.glove_rate_hz},
        {"stereo_fps", m.devices.stereo_fps},
    };
    return R::ok(AcceptedBundle{root, std::move(summary)});
  } catch (const bundle::BundleError& e) {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
    // The file names the part at fault, the field narrows it down; a
    // problem of the archive itself is one of the request body. The
    // gateway's own paths are not told to clients.
    const bool archive = e.file().empty() || e.file().rfind(tar.string(), 0) == 0 ||
                         std::filesystem::path(e.file()).is_absolute();
    std::string field = archive ? "body" : e.file();
    if (!archive && !e.field().empty()) field += ":" + e.field();
    std::string message = e.what();
    for (const std::string& p : {tar.string(), dir.string()}) {
      for (auto at = message.find(p); !p.empty() && at != std::string::npos; at = message.find(p)) {
        message.replace(at, p.size(), p == tar.string() ? "the uploaded archive" : "the bundle");
      }
    }
    return R::fail(BundleProblem{message, field});
  }
}

}  // namespace pbd::gateway
