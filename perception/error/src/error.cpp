#include "pbd/perception/error/error.hpp"

namespace pbd::perception {

std::string_view to_string(ErrorCode c) noexcept {
  switch (c) {
    case ErrorCode::kImageSize:
      return "image_size";
    case ErrorCode::kImageType:
      return "image_type";
    case ErrorCode::kCalibrationMissing:
      return "calibration_missing";
    case ErrorCode::kCalibrationInconsistent:
      return "calibration_inconsistent";
    case ErrorCode::kNoValidDisparity:
      return "no_valid_disparity";
    case ErrorCode::kEmptyCloud:
      return "empty_cloud";
    case ErrorCode::kNoTable:
      return "no_table";
    case ErrorCode::kBadOption:
      return "bad_option";
    case ErrorCode::kIo:
      return "io";
    case ErrorCode::kEmptyRegion:
      return "empty_region";
    case ErrorCode::kNoSaturatedPixels:
      return "no_saturated_pixels";
  }
  return "?";
}

}  // namespace pbd::perception
