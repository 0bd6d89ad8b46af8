#pragma once

// The robot pbd ships (data/robot), loaded once per test binary.

#include <string>

#include "pbd/planning/robot/robot_model.hpp"

namespace pbd::planning::test {

/// data/robot/pbd_dual_pa10.{urdf,srdf}, loaded on first use.
const RobotModel& robot();
/// Text of data/robot/<file>.
std::string robot_file(const std::string& file);

}  // namespace pbd::planning::test
