#include "robot_fixture.hpp"

#include <fstream>
#include <sstream>

namespace pbd::planning::test {

const RobotModel& robot() {
  static const RobotModel model =
      RobotModel::load(PBD_ROBOT_DIR "/pbd_dual_pa10.urdf", PBD_ROBOT_DIR "/pbd_dual_pa10.srdf");
  return model;
}

std::string robot_file(const std::string& file) {
  std::ifstream in(std::string(PBD_ROBOT_DIR) + "/" + file);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace pbd::planning::test
