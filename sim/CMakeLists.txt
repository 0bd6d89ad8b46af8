# pbd::sim — synthetic devices: the glove, the magnetic fingertip tracker, the
# stereo scene renderer (plain image structs, no OpenCV); the kinematic robot follows.
# Bundles (bundle.hpp): PNG frames through libpng, archives through libarchive (both private).
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
pkg_check_modules(ARCHIVE REQUIRED IMPORTED_TARGET libarchive)
pbd_library(sim
  SOURCES src/glove.cpp src/tracker.cpp src/stereo_scene.cpp src/stereo_renderer.cpp src/task_script.cpp
          src/assembly.cpp src/bundle_io.cpp src/bundle_tar.cpp src/bundle_render.cpp src/png_io.cpp
  DEPS pbd::api Eigen3::Eigen Threads::Threads
  PRIVATE_DEPS nlohmann_json::nlohmann_json PkgConfig::PNG PkgConfig::ARCHIVE)
