cmake_minimum_required(VERSION 3.25)
project(pbd VERSION 0.1.0 LANGUAGES C CXX)

# pbd: programming by demonstration backend. docs/ARCHITECTURE.md maps the folders.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PBD_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PBD_BUILD_TESTS "Build the tests and benchmarks" ON)

find_program(PBD_CCACHE ccache)
if(PBD_CCACHE)
  set(CMAKE_C_COMPILER_LAUNCHER ${PBD_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${PBD_CCACHE})
endif()

if(PBD_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

include(cmake/PbdTargets.cmake)

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(CycloneDDS REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(SQLite3 REQUIRED)
pkg_check_modules(PQXX REQUIRED IMPORTED_TARGET libpqxx)
pkg_check_modules(PQ REQUIRED IMPORTED_TARGET libpq)
find_package(prometheus-cpp REQUIRED)

# Dependency order (docs/ARCHITECTURE.md, the library map):
# api <- bundle, store, perception/*, learning/*, planning/*, sim/* <- services.
add_subdirectory(api)
add_subdirectory(bundle)
add_subdirectory(store)
add_subdirectory(perception)
add_subdirectory(learning)
add_subdirectory(planning)
add_subdirectory(sim)
add_subdirectory(services)

if(PBD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
