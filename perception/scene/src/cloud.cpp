#include "pbd/perception/scene/cloud.hpp"

#include <cmath>
#include <limits>

#include "pbd/perception/error/error.hpp"
#include "pbd/perception/scene/pcl_access.hpp"

namespace pbd::perception {

struct PointCloud::Impl {
  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  std::size_t valid = 0;
  std::vector<Eigen::Vector3f> far;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
};

PointCloud::PointCloud() : impl_(std::make_unique<Impl>()) {}
PointCloud::~PointCloud() = default;
PointCloud::PointCloud(PointCloud&&) noexcept = default;
PointCloud& PointCloud::operator=(PointCloud&&) noexcept = default;
PointCloud::PointCloud(const PointCloud& o) : impl_(std::make_unique<Impl>(*o.impl_)) {}
PointCloud& PointCloud::operator=(const PointCloud& o) {
  if (this != &o) impl_ = std::make_unique<Impl>(*o.impl_);
  return *this;
}

int PointCloud::width() const noexcept { return static_cast<int>(impl_->cloud.width); }
int PointCloud::height() const noexcept { return static_cast<int>(impl_->cloud.height); }
std::size_t PointCloud::valid_count() const noexcept { return impl_->valid; }
bool PointCloud::valid(int u, int v) const noexcept { return std::isfinite(impl_->cloud(u, v).x); }
Eigen::Vector3f PointCloud::point(int u, int v) const noexcept {
  const auto& p = impl_->cloud(u, v);
  return {p.x, p.y, p.z};
}
std::array<std::uint8_t, 3> PointCloud::colour(int u, int v) const noexcept {
  const auto& p = impl_->cloud(u, v);
  return {p.r, p.g, p.b};
}
std::vector<Eigen::Vector3f> PointCloud::valid_points() const {
  std::vector<Eigen::Vector3f> out;
  out.reserve(impl_->valid);
  for (const auto& p : impl_->cloud.points) {
    if (std::isfinite(p.x)) out.emplace_back(p.x, p.y, p.z);
  }
  return out;
}
const std::vector<Eigen::Vector3f>& PointCloud::far_points() const noexcept { return impl_->far; }
const Eigen::Vector3d& PointCloud::sensor_origin() const noexcept { return impl_->origin; }

const pcl::PointCloud<pcl::PointXYZRGB>& CloudAccess::pcl(const PointCloud& c) noexcept {
  return c.impl_->cloud;
}
pcl::PointCloud<pcl::PointXYZRGB>& CloudAccess::pcl(PointCloud& c) noexcept {
  return c.impl_->cloud;
}

void depth_to_cloud(const api::DepthImage& depth, const api::ImageRgb8& colour,
                    const api::StereoRig& rig, PointCloud& out, double far_range_m) {
  const int w = rig.left.width, h = rig.left.height;
  if (depth.width != w || depth.height != h || depth.channels != 1 ||
      depth.data.size() != depth.pixels()) {
    throw PerceptionError(ErrorCode::kImageSize, "depth",
                          std::to_string(depth.width) + "x" + std::to_string(depth.height),
                          "the rig's images are " + std::to_string(w) + "x" + std::to_string(h));
  }
  if (colour.width != w || colour.height != h) {
    throw PerceptionError(
        ErrorCode::kImageSize, "colour",
        std::to_string(colour.width) + "x" + std::to_string(colour.height),
        "differs from the depth image's " + std::to_string(w) + "x" + std::to_string(h));
  }
  if (colour.channels != 3 || colour.data.size() != colour.pixels() * 3) {
    throw PerceptionError(ErrorCode::kImageType, "colour.channels", std::to_string(colour.channels),
                          "must be 3 (RGB)");
  }
  auto& c = CloudAccess::pcl(out);
  c.width = static_cast<std::uint32_t>(w);
  c.height = static_cast<std::uint32_t>(h);
  c.is_dense = false;
  c.points.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  const Eigen::Matrix3f r = rig.table_from_left.linear().cast<float>();
  const Eigen::Vector3f t = rig.table_from_left.translation().cast<float>();
  c.sensor_origin_ = Eigen::Vector4f(t.x(), t.y(), t.z(), 1.0f);
  c.sensor_orientation_ = Eigen::Quaternionf(r);
  const float fx = static_cast<float>(rig.left.fx), fy = static_cast<float>(rig.left.fy);
  const float cx = static_cast<float>(rig.left.cx), cy = static_cast<float>(rig.left.cy);
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  std::size_t valid = 0;
  auto& far = out.impl_->far;
  far.clear();
  const auto zfar = static_cast<float>(far_range_m);
  for (int v = 0; v < h; ++v) {
    const float* z = depth.row(v);
    const std::uint8_t* rgb = colour.row(v);
    pcl::PointXYZRGB* dst = &c.points[static_cast<std::size_t>(v) * static_cast<std::size_t>(w)];
    const float y0 = (static_cast<float>(v) - cy) / fy;
    for (int u = 0; u < w; ++u) {
      pcl::PointXYZRGB& p = dst[u];
      const std::uint8_t* px = rgb + static_cast<std::ptrdiff_t>(3) * u;
      p.r = px[0];
      p.g = px[1];
      p.b = px[2];
      p.a = 255;
      const float zz = z[u];
      if (!std::isfinite(zz)) {
        p.x = p.y = p.z = kNaN;
        if (zz > 0 && far_range_m > 0)
          far.push_back(
              r * Eigen::Vector3f((static_cast<float>(u) - cx) / fx * zfar, y0 * zfar, zfar) + t);
        continue;
      }
      const Eigen::Vector3f q =
          r * Eigen::Vector3f((static_cast<float>(u) - cx) / fx * zz, y0 * zz, zz) + t;
      p.x = q.x();
      p.y = q.y();
      p.z = q.z();
      ++valid;
    }
  }
  out.impl_->valid = valid;
  out.impl_->origin = rig.table_from_left.translation();
  if (valid == 0)
    throw PerceptionError(ErrorCode::kEmptyCloud, "depth", "all NaN", "no pixel has a depth");
}

}  // namespace pbd::perception
