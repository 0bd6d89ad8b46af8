#pragma once

// Private to pbd::sim: the motion profile the device simulators share.

#include <algorithm>

namespace pbd::sim::detail {

/// Minimum-jerk profile from 0 to 1 as `u` goes from 0 to 1 (clamped
/// outside): zero velocity and acceleration at both ends, as human
/// point-to-point movements are.
inline double min_jerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10 - 15 * u + 6 * u * u);
}

}  // namespace pbd::sim::detail
