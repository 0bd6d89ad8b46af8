// pbd-eval bundle (bundle_cmd.hpp).

#include "bundle_cmd.hpp"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>

#include "pbd/bundle/bundle.hpp"
#include "pbd/sim/demonstration/demonstration.hpp"

namespace pbd::eval {

namespace fs = std::filesystem;

CLI::App* add_bundle_command(CLI::App& app, BundleCmdOptions& o) {
  auto* b = app.add_subcommand(
      "bundle", "write a simulated demonstration (held-out glove subject) as a bundle");
  b->add_option("--task", o.task, "pour (Ogawara et al. 6.1) or table (Ekvall & Kragic Table I)")
      ->check(CLI::IsMember({"pour", "table", "table_setting"}));
  b->add_option("--seed", o.seed,
                "simulation seed: glove subject 0 of it, simulator seed+1, script seed+2");
  b->add_option("--out", o.out, "bundle directory to write (must not exist or be empty)")
      ->required();
  b->add_option("--fps", o.fps, "stereo pairs per second")->check(CLI::Range(0.1, 60.0));
  b->add_option("--width", o.width, "image width, pixels")->check(CLI::Range(32, 4096));
  b->add_option("--height", o.height, "image height, pixels")->check(CLI::Range(32, 4096));
  b->add_option("--noise", o.noise_sigma, "camera noise sd, grey levels")
      ->check(CLI::Range(0.0, 50.0));
  b->add_option("--supersample", o.supersample, "rays per pixel along each axis (box filter)")
      ->check(CLI::Range(1, 7));
  b->add_option("--texture-detail", o.texture_detail,
                "weight of the fine texture component, 0-1 (1: as the stereo tests render)")
      ->check(CLI::Range(0.0, 1.0));
  b->add_flag("--tar", o.tar, "also write <out>.tar (manifest.json at the archive's top)");
  return b;
}

namespace {

std::uintmax_t tree_bytes(const fs::path& dir) {
  std::uintmax_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) n += e.file_size();
  }
  return n;
}

}  // namespace

int run_bundle(const BundleCmdOptions& o) {
  const std::string task = o.task == "table" ? "table_setting" : o.task;
  const sim::TaskRecording rec = sim::simulate_demonstration(task, o.seed);
  sim::DemonstrationRenderOptions ro;
  ro.fps = o.fps;
  ro.width = o.width;
  ro.height = o.height;
  ro.noise.sigma = o.noise_sigma;
  ro.noise_seed = o.seed * 1000;
  ro.tracker_seed = o.seed;
  ro.supersample = o.supersample;
  // The table setting spans the whole table: the head pair moved back.
  if (task == "table_setting") ro.camera_pose = sim::wide_camera_pose();
  ro.texture_detail = o.texture_detail;
  const std::string name =
      (task == "pour" ? "pour" : "table-setting") + std::string(", seed ") + std::to_string(o.seed);
  const bundle::BundleManifest mf = sim::write_demonstration_bundle(o.out, rec, name, task, ro);
  std::printf("bundle %s: task %s, glove and tracker subject 0 of seed %llu (held out), %.1f s\n",
              o.out.c_str(), task.c_str(), static_cast<unsigned long long>(o.seed), mf.duration_s);
  std::printf(
      "  glove samples left %zu right %zu, tracker samples left %zu right %zu, frames %zu at %.1f "
      "fps, %dx%d\n",
      mf.glove_samples[0], mf.glove_samples[1], mf.tracker_samples[0], mf.tracker_samples[1],
      mf.frames, mf.devices.stereo_fps, mf.devices.image_width, mf.devices.image_height);
  std::printf("  size %.2f MB\n", static_cast<double>(tree_bytes(o.out)) / 1e6);
  // What the first frame shows of each object (left camera's labels).
  const sim::DemonstrationRenderer r(rec, ro);
  sim::StereoFrame f;
  r.render(0, f);
  for (std::size_t i = 0; i < rec.script.objects.size(); ++i) {
    std::size_t px = 0;
    for (auto id : f.ids.data) px += id == sim::kFirstObjectId + i;
    const Eigen::Vector3d p = rec.script.objects[i].position;
    const Eigen::Vector3d c = r.rig().table_from_left.inverse() * p;
    const Eigen::Vector2d uv = r.rig().left.project(c);
    std::printf(
        "  %-7s at (%+.2f, %+.2f) m: projects to (%.0f, %.0f), %zu pixels seen in frame 0\n",
        rec.script.objects[i].label.c_str(), p.x(), p.y(), uv.x(), uv.y(), px);
  }
  if (o.tar) {
    const fs::path tar = fs::path(o.out).string() + ".tar";
    bundle::write_bundle_tar(o.out, tar);
    std::printf("  tar %s: %.2f MB\n", tar.c_str(), static_cast<double>(fs::file_size(tar)) / 1e6);
  }
  return 0;
}

}  // namespace pbd::eval
