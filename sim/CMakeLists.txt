# sim/: pbd's simulated world (one library per folder).
#   devices/        the data glove, the fingertip tracker, task scripts, assembly
#   stereo/         the stereo scene and its renderer (plain image structs)
#   demonstration/  a performed task rendered into a demonstration bundle
add_subdirectory(devices)
add_subdirectory(stereo)
add_subdirectory(demonstration)
