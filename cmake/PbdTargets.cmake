# Helpers that give every pbd target the same compile settings.

# Warnings are errors on our own code only; generated IDL code and third-party
# headers (included as SYSTEM) are left alone.
function(pbd_target_defaults target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror)
  if(PBD_SANITIZE)
    # GCC 12's -Wmaybe-uninitialized misfires inside libstdc++'s std::regex
    # (std::function in _NFA) under -fsanitize=address: a false positive
    # that stops the sanitizer build of tests/support/json_schema.cpp. The
    # normal build keeps the warning as an error.
    target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized)
  endif()
  target_compile_features(${target} PUBLIC cxx_std_20)
endfunction()

# pbd_library(<name> SOURCES ... DEPS ... PRIVATE_DEPS ...): the one library
# target of a folder. <name> is the folder's path with '_' for '/'
# (learning_hmm for learning/hmm/); the target is pbd_<name> with the alias
# pbd::<lib>::<part> (pbd::learning::hmm), or pbd::<name> for a top-level
# folder (pbd::api). Public headers live in <folder>/include/pbd/<lib>/<part>/.
function(pbd_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(pbd_${name} ${ARG_SOURCES})
  string(REGEX REPLACE "^([a-z]+)_" "\\1::" alias "${name}")
  add_library(pbd::${alias} ALIAS pbd_${name})
  target_include_directories(pbd_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(pbd_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  pbd_target_defaults(pbd_${name})
endfunction()

# pbd_executable(<name> SOURCES ... DEPS ...)
function(pbd_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  pbd_target_defaults(${name})
endfunction()
