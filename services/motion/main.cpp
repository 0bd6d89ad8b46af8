// pbd-motion: object matching in the new scene, dual-arm planning with priority fallbacks.
// The framework gives it config, logging, DDS, heartbeat and ping; the
// capability issues attach its work in the setup function.

#include "pbd/common/service.hpp"

int main(int argc, char** argv) {
  return pbd::common::run_service(argc, argv, "motion", [](pbd::common::ServiceContext&) {});
}
