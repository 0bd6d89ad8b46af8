// pbd-learning: online gesture spotting, grasp recognition, task models, model store.
// The framework gives it config, logging, DDS, heartbeat and ping; the
// capability issues attach its work in the setup function.

#include "pbd/common/service.hpp"

int main(int argc, char** argv) {
  return pbd::common::run_service(argc, argv, "learning", [](pbd::common::ServiceContext&) {});
}
