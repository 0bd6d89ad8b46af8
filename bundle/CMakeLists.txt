# pbd::bundle — demonstration bundles (docs/bundle.md): the checked reader, the
# writer, the playback order, safe tar. PNG through libpng, archives through
# libarchive (both private).
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
pkg_check_modules(ARCHIVE REQUIRED IMPORTED_TARGET libarchive)
pbd_library(bundle
  SOURCES src/bundle_io.cpp src/bundle_writer.cpp src/bundle_tar.cpp src/png_io.cpp
  DEPS pbd::api Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json PkgConfig::PNG PkgConfig::ARCHIVE)
