#pragma once

// Test support: where a test's processes log and which DDS domain it uses,
// as CMake and CTest give them (tests/CMakeLists.txt's pbd_test()). Header
// only: PBD_TEST_LOG_DIR is defined per test binary.

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace pbd::test {

/// <PBD_TEST_LOG_DIR>/<name of the running test>: the log folder of the
/// processes the current test starts.
inline std::filesystem::path log_dir() {
  return std::filesystem::path(PBD_TEST_LOG_DIR) /
         ::testing::UnitTest::GetInstance()->current_test_info()->name();
}

/// The DDS domain CTest gave this binary ($PBD_DDS_DOMAIN), 0 when unset.
inline std::uint32_t domain() {
  const char* d = std::getenv("PBD_DDS_DOMAIN");
  return d != nullptr && *d != '\0' ? static_cast<std::uint32_t>(std::stoul(d)) : 0;
}

}  // namespace pbd::test
