// pbd-devices: sensor playback and simulation: glove, tracker, stereo frames.
// The framework gives it config, logging, DDS, heartbeat and ping; the
// capability issues attach its work in the setup function.

#include "pbd/common/service.hpp"

int main(int argc, char** argv) {
  return pbd::common::run_service(argc, argv, "devices", [](pbd::common::ServiceContext&) {});
}
