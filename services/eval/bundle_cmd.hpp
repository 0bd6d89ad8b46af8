#pragma once

// pbd-eval bundle: writes a simulated demonstration as a bundle (docs/bundle.md).

#include <cstdint>
#include <string>

namespace CLI {
class App;
}

namespace pbd::eval {

struct BundleCmdOptions {
  std::string task = "pour";  ///< pour, table
  std::uint64_t seed = 901;   ///< simulation seed (glove subject 0 of it: held out)
  std::string out;            ///< bundle directory to write
  double fps = 5;
  int width = 280;
  int height = 200;
  double noise_sigma = 1.0;  ///< camera noise, grey levels
  int supersample = 1;
  double texture_detail =
      0.25;          ///< RenderOptions::texture_detail         ///< rays per pixel along each axis
  bool tar = false;  ///< also write <out>.tar
};

/// Adds the "bundle" subcommand to `app`, filling `o`.
CLI::App* add_bundle_command(CLI::App& app, BundleCmdOptions& o);

/// Writes the bundle and prints its counts, duration, size and what each
/// object's first frame shows; returns the exit code.
int run_bundle(const BundleCmdOptions& o);

}  // namespace pbd::eval
