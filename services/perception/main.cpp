// pbd-perception: frame ring buffer, depth, table removal, octomap, histograms at attention points.
// The framework gives it config, logging, DDS, heartbeat and ping; the
// capability issues attach its work in the setup function.

#include "pbd/common/service.hpp"

int main(int argc, char** argv) {
  return pbd::common::run_service(argc, argv, "perception", [](pbd::common::ServiceContext&) {});
}
