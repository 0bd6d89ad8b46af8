#pragma once

// Small helpers shared by the fallback and task planners' explanations.

#include <cmath>
#include <string>

#include "pbd/api/hand.hpp"

namespace pbd::planning::detail {

/// `metres` as whole centimetres for a person: "41 cm".
inline std::string cm(double metres) { return std::to_string(std::lround(metres * 100)) + " cm"; }

/// The hand that is not `h`.
inline api::Hand other(api::Hand h) {
  return h == api::Hand::kLeft ? api::Hand::kRight : api::Hand::kLeft;
}

}  // namespace pbd::planning::detail
