#pragma once

// The typed error of the perception library: bad input at its API boundary
// (images of different sizes or types, a missing or inconsistent
// calibration, a frame with no valid disparity, an empty cloud). It is an
// api::InputError, so its message names the field and the value; code()
// tells the service which counter to bump.

#include <string>
#include <string_view>

#include "pbd/api/error.hpp"

namespace pbd::perception {

/// What was wrong with the input.
enum class ErrorCode {
  kImageSize = 0,                ///< images of different sizes, or not the calibrated size
  kImageType = 1,                ///< wrong channel count, or an empty image
  kCalibrationMissing = 2,       ///< no calibration file, or a key missing in it
  kCalibrationInconsistent = 3,  ///< calibration values that do not fit together
  kNoValidDisparity = 4,         ///< the matcher found no valid disparity in the frame
  kEmptyCloud = 5,               ///< a cloud with no valid point
  kNoTable = 6,                  ///< no table plane in the cloud
  kBadOption = 7,                ///< an option out of its range
  kIo = 8,                       ///< a file that cannot be read or written
  kEmptyRegion = 9,              ///< an object region (mask) with no pixel
  kNoSaturatedPixels = 10,  ///< a region none of whose pixels passes the hue histogram's thresholds
};
inline constexpr int kErrorCodeCount = 11;
/// snake_case name: "image_size", "image_type", ...
[[nodiscard]] std::string_view to_string(ErrorCode c) noexcept;

/// Bad input to the perception library.
class PerceptionError : public api::InputError {
 public:
  PerceptionError(ErrorCode code, std::string field, std::string value, const std::string& reason)
      : api::InputError(std::move(field), std::move(value), reason), code_(code) {}
  [[nodiscard]] ErrorCode code() const noexcept { return code_; }

 private:
  ErrorCode code_;
};

}  // namespace pbd::perception
