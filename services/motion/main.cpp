// pbd-motion: the motion service (motion_service.hpp) run as a process.

#include <memory>

#include "motion_service.hpp"

int main(int argc, char** argv) {
  std::unique_ptr<pbd::motion_service::MotionService> service;
  const int code =
      pbd::common::run_service(argc, argv, "motion", [&](pbd::common::ServiceContext& ctx) {
        service = std::make_unique<pbd::motion_service::MotionService>(ctx);
      });
  service.reset();
  return code;
}
