#include "pbd/perception/scene/table.hpp"

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <cmath>

#include "pbd/perception/error/error.hpp"
#include "pbd/perception/scene/pcl_access.hpp"

namespace pbd::perception {

namespace {

// Euclidean clustering of the candidate points through their image
// neighbourhoods: union-find over links between candidates at most
// image_window_px apart in the image and cluster_tolerance_m apart in space.
std::vector<pcl::PointIndices> organised_clusters(const pcl::PointCloud<pcl::PointXYZ>& pts,
                                                  const std::vector<int>& pixel_of, int w, int h,
                                                  const TableOptions& o) {
  const int n = static_cast<int>(pts.size());
  std::vector<int> at(static_cast<std::size_t>(w) * static_cast<std::size_t>(h),
                      -1);  // pixel -> candidate
  for (int i = 0; i < n; ++i)
    at[static_cast<std::size_t>(pixel_of[static_cast<std::size_t>(i)])] = i;
  std::vector<int> parent(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) parent[static_cast<std::size_t>(i)] = i;
  const auto find = [&parent](int i) {
    while (parent[static_cast<std::size_t>(i)] != i) {
      parent[static_cast<std::size_t>(i)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(i)])];
      i = parent[static_cast<std::size_t>(i)];
    }
    return i;
  };
  const float tol2 = static_cast<float>(o.cluster_tolerance_m * o.cluster_tolerance_m);
  const int r = std::max(1, o.image_window_px);
  for (int i = 0; i < n; ++i) {
    const int pix = pixel_of[static_cast<std::size_t>(i)];
    const int u = pix % w, v = pix / w;
    const auto& p = pts[static_cast<std::size_t>(i)];
    // Half the window (later pixels only): each pair is looked at once.
    for (int dv = 0; dv <= r; ++dv) {
      if (v + dv >= h) break;
      for (int du = -r; du <= r; ++du) {
        if ((dv == 0 && du <= 0) || u + du < 0 || u + du >= w) continue;
        const int j = at[static_cast<std::size_t>(v + dv) * static_cast<std::size_t>(w) +
                         static_cast<std::size_t>(u + du)];
        if (j < 0) continue;
        const auto& q = pts[static_cast<std::size_t>(j)];
        const float dx = p.x - q.x, dy = p.y - q.y, dz = p.z - q.z;
        if (dx * dx + dy * dy + dz * dz > tol2) continue;
        const int a = find(i), b = find(j);
        if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
      }
    }
  }
  std::vector<int> cluster_of(static_cast<std::size_t>(n), -1);
  std::vector<pcl::PointIndices> clusters;
  for (int i = 0; i < n; ++i) {
    const int root = find(i);
    int& c = cluster_of[static_cast<std::size_t>(root)];
    if (c < 0) {
      c = static_cast<int>(clusters.size());
      clusters.emplace_back();
    }
    clusters[static_cast<std::size_t>(c)].indices.push_back(i);
  }
  std::vector<pcl::PointIndices> out;
  for (auto& c : clusters) {
    const auto size = static_cast<int>(c.indices.size());
    if (size >= o.min_cluster_points && size <= o.max_cluster_points) out.push_back(std::move(c));
  }
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a.indices.size() > b.indices.size(); });
  return out;
}

}  // namespace

TableSegmenter::TableSegmenter(TableOptions options) : options_(std::move(options)) {
  const auto& o = options_;
  for (const auto& [name, v] : {std::pair{"plane_tolerance_m", o.plane_tolerance_m},
                                {"cluster_tolerance_m", o.cluster_tolerance_m},
                                {"min_height_m", o.min_height_m}}) {
    if (!(v > 0))
      throw PerceptionError(ErrorCode::kBadOption, name, std::to_string(v), "must be positive");
  }
  if (!(o.max_height_m > o.min_height_m)) {
    throw PerceptionError(ErrorCode::kBadOption, "max_height_m", std::to_string(o.max_height_m),
                          "must be above min_height_m");
  }
  if (o.ransac_iterations < 1 || o.ransac_stride < 1 || o.min_cluster_points < 1) {
    throw PerceptionError(ErrorCode::kBadOption, "ransac_iterations",
                          std::to_string(o.ransac_iterations),
                          "iterations, stride and min_cluster_points must be at least 1");
  }
  if (options_.method == TableMethod::kKnownGeometry) {
    const Eigen::Vector3d n = o.known_plane.head<3>();
    if (std::abs(n.norm() - 1) > 1e-6 || n.z() <= 0) {
      throw PerceptionError(ErrorCode::kBadOption, "known_plane", "",
                            "normal must be a unit vector pointing up");
    }
  }
}

TableScene TableSegmenter::segment(const PointCloud& cloud) const {
  const auto& o = options_;
  const auto& pc = CloudAccess::pcl(cloud);
  if (cloud.valid_count() == 0 || pc.empty()) {
    throw PerceptionError(ErrorCode::kEmptyCloud, "cloud",
                          std::to_string(pc.width) + "x" + std::to_string(pc.height),
                          "no valid point");
  }
  TableScene scene;
  if (o.method == TableMethod::kKnownGeometry) {
    scene.table.normal = o.known_plane.head<3>();
    scene.table.offset = o.known_plane.w();
  } else {
    // RANSAC on a subsample of the points over the table top.
    auto sample = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    std::size_t k = 0;
    for (const auto& p : pc.points) {
      if (!std::isfinite(p.x)) continue;
      if ((k++ % static_cast<std::size_t>(o.ransac_stride)) != 0) continue;
      if (!o.table_extent.contains(Eigen::Vector2d(p.x, p.y))) continue;
      sample->push_back(pcl::PointXYZ(p.x, p.y, p.z));
    }
    if (sample->size() < 3)
      throw PerceptionError(ErrorCode::kNoTable, "cloud", std::to_string(sample->size()),
                            "too few points over the table");
    pcl::SACSegmentation<pcl::PointXYZ> seg;
    seg.setOptimizeCoefficients(true);
    seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
    seg.setAxis(Eigen::Vector3f::UnitZ());
    seg.setEpsAngle(o.max_tilt_rad);
    seg.setMethodType(pcl::SAC_RANSAC);
    seg.setDistanceThreshold(o.plane_tolerance_m);
    seg.setMaxIterations(o.ransac_iterations);
    seg.setInputCloud(sample);
    pcl::PointIndices inliers;
    pcl::ModelCoefficients coeff;
    seg.segment(inliers, coeff);
    if (inliers.indices.size() < 3 || coeff.values.size() != 4) {
      throw PerceptionError(
          ErrorCode::kNoTable, "cloud", std::to_string(sample->size()) + " points",
          "no plane within " + std::to_string(o.max_tilt_rad) + " rad of the table's orientation");
    }
    Eigen::Vector4d c(coeff.values[0], coeff.values[1], coeff.values[2], coeff.values[3]);
    c /= c.head<3>().norm();
    if (c.z() < 0) c = -c;
    scene.table.normal = c.head<3>();
    scene.table.offset = c.w();
  }

  // Table removal: points on the plane go to the table mask, points above it to the candidates.
  const int w = static_cast<int>(pc.width), h = static_cast<int>(pc.height);
  scene.table_mask = api::ImageGray8(w, h, 1, 0);
  auto above = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  std::vector<int> pixel_of;  // index into the organised cloud
  const Eigen::Vector3f n = scene.table.normal.cast<float>();
  const auto off = static_cast<float>(scene.table.offset);
  const Eigen::AlignedBox2f extent(
      o.table_extent.min().cast<float>() - Eigen::Vector2f::Constant(0.02f),
      o.table_extent.max().cast<float>() + Eigen::Vector2f::Constant(0.02f));
  for (int i = 0; i < w * h; ++i) {
    const auto& p = pc.points[static_cast<std::size_t>(i)];
    if (!std::isfinite(p.x)) continue;
    const float ht = n.x() * p.x + n.y() * p.y + n.z() * p.z + off;
    if (std::abs(ht) <= o.plane_tolerance_m) {
      scene.table_mask.data[static_cast<std::size_t>(i)] = 255;
      ++scene.table.inliers;
      continue;
    }
    if (ht < o.min_height_m || ht > o.max_height_m || !extent.contains(Eigen::Vector2f(p.x, p.y)))
      continue;
    above->push_back(pcl::PointXYZ(p.x, p.y, p.z));
    pixel_of.push_back(i);
  }
  scene.object_points = above->size();
  if (above->empty()) return scene;

  std::vector<pcl::PointIndices> clusters;
  if (o.clustering == Clustering::kKdTree) {
    auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
    tree->setInputCloud(above);
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
    ec.setClusterTolerance(o.cluster_tolerance_m);
    ec.setMinClusterSize(o.min_cluster_points);
    ec.setMaxClusterSize(o.max_cluster_points);
    ec.setSearchMethod(tree);
    ec.setInputCloud(above);
    ec.extract(clusters);  // largest first
  } else {
    clusters = organised_clusters(*above, pixel_of, w, h, o);
  }
  for (const auto& cl : clusters) {
    ObjectRegion r;
    r.mask = api::ImageGray8(w, h, 1, 0);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int idx : cl.indices) {
      const auto& p = (*above)[static_cast<std::size_t>(idx)];
      const Eigen::Vector3d q(p.x, p.y, p.z);
      sum += q;
      r.extent.extend(q);
      const int pix = pixel_of[static_cast<std::size_t>(idx)];
      r.mask.data[static_cast<std::size_t>(pix)] = 255;
      r.pixels.extend(Eigen::Vector2i(pix % w, pix / w));
    }
    r.points = cl.indices.size();
    r.centroid = sum / static_cast<double>(r.points);
    scene.objects.push_back(std::move(r));
  }
  return scene;
}

}  // namespace pbd::perception
