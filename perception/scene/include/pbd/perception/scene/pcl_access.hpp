#pragma once

// The PCL cloud inside a perception::PointCloud, for code that wants PCL's
// algorithms. Includes PCL's point-cloud headers: include it only there.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "pbd/perception/scene/cloud.hpp"

namespace pbd::perception {

/// Gives the organised pcl::PointCloud<pcl::PointXYZRGB> (table frame, m;
/// NaN points where there is no depth; is_dense false; sensor_origin_ set).
struct CloudAccess {
  [[nodiscard]] static const pcl::PointCloud<pcl::PointXYZRGB>& pcl(const PointCloud& c) noexcept;
  [[nodiscard]] static pcl::PointCloud<pcl::PointXYZRGB>& pcl(PointCloud& c) noexcept;
};

}  // namespace pbd::perception
