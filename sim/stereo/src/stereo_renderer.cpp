#include "pbd/sim/stereo/stereo_renderer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <thread>

#include "pbd/api/error.hpp"

namespace pbd::sim {

namespace {

using Vec3 = Eigen::Vector3d;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// ----------------------------------------------------------------- textures

inline std::uint32_t hash3(std::int32_t x, std::int32_t y, std::int32_t z, std::uint32_t seed) {
  std::uint32_t h = seed ^ 0x9E3779B9U;
  h ^= static_cast<std::uint32_t>(x) * 0x85EBCA6BU;
  h = (h << 13) | (h >> 19);
  h ^= static_cast<std::uint32_t>(y) * 0xC2B2AE35U;
  h = (h << 13) | (h >> 19);
  h ^= static_cast<std::uint32_t>(z) * 0x27D4EB2FU;
  h ^= h >> 16;
  h *= 0x7FEB352DU;
  h ^= h >> 15;
  h *= 0x846CA68BU;
  h ^= h >> 16;
  return h;
}

inline double lattice(std::int32_t x, std::int32_t y, std::int32_t z, std::uint32_t seed) {
  return static_cast<double>(hash3(x, y, z, seed) & 0xFFFFFFU) * (1.0 / 16777215.0);
}

inline double smooth(double t) { return t * t * (3 - 2 * t); }

// Value noise in [0, 1] at point p (lattice spacing 1), trilinear with a smoothstep.
double value_noise(const Vec3& p, std::uint32_t seed) {
  const double fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
  const auto ix = static_cast<std::int32_t>(fx), iy = static_cast<std::int32_t>(fy),
             iz = static_cast<std::int32_t>(fz);
  const double tx = smooth(p.x() - fx), ty = smooth(p.y() - fy), tz = smooth(p.z() - fz);
  const auto lerp = [](double a, double b, double t) { return a + (b - a) * t; };
  const double c00 = lerp(lattice(ix, iy, iz, seed), lattice(ix + 1, iy, iz, seed), tx);
  const double c10 = lerp(lattice(ix, iy + 1, iz, seed), lattice(ix + 1, iy + 1, iz, seed), tx);
  const double c01 = lerp(lattice(ix, iy, iz + 1, seed), lattice(ix + 1, iy, iz + 1, seed), tx);
  const double c11 =
      lerp(lattice(ix, iy + 1, iz + 1, seed), lattice(ix + 1, iy + 1, iz + 1, seed), tx);
  return lerp(lerp(c00, c10, ty), lerp(c01, c11, ty), tz);
}

// Value noise in [0, 1] on the plane z = 0 (half the work of value_noise).
double value_noise_2d(double x, double y, std::uint32_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int32_t>(fx), iy = static_cast<std::int32_t>(fy);
  const double tx = smooth(x - fx), ty = smooth(y - fy);
  const auto lerp = [](double a, double b, double t) { return a + (b - a) * t; };
  return lerp(lerp(lattice(ix, iy, 0, seed), lattice(ix + 1, iy, 0, seed), tx),
              lerp(lattice(ix, iy + 1, 0, seed), lattice(ix + 1, iy + 1, 0, seed), tx), ty);
}

struct Material {
  bool planar = false;         // texture varies with x and y only (table, floor)
  Vec3 colour{0.5, 0.5, 0.5};  // linear-ish 0..1
  Vec3 pattern{0.5, 0.5, 0.5};
  double scale = 0.01;  // feature size, m
  std::uint32_t seed = 1;
  bool chessboard = false;
  double square = 0.025;
  int cols = 9, rows = 6;
};

Vec3 to_unit(const std::array<std::uint8_t, 3>& c) { return Vec3(c[0], c[1], c[2]) / 255.0; }

// Albedo of a material at point p of its texture frame.
// `detail` scales the fine component (RenderOptions::texture_detail).
Vec3 albedo(const Material& m, const Vec3& p, double detail) {
  if (m.chessboard) {
    const double s = m.square;
    const double x = p.x(), y = p.y();
    if (x < -s || y < -s || x > m.cols * s || y > m.rows * s)
      return Vec3(0.92, 0.92, 0.92);  // white margin
    const auto ix = static_cast<long>(std::floor(x / s)), iy = static_cast<long>(std::floor(y / s));
    return ((ix + iy) & 1) != 0 ? Vec3(0.9, 0.9, 0.9) : Vec3(0.06, 0.06, 0.06);
  }
  const Vec3 q = p / m.scale;
  double coarse = 0, fine = 0;
  if (m.planar) {
    coarse = value_noise_2d(q.x(), q.y(), m.seed);
    fine = value_noise_2d(q.x() * 3.1 + 17.3, q.y() * 3.1 + 5.1, m.seed + 7);
  } else {
    coarse = value_noise(q, m.seed);
    fine = value_noise(q * 3.1 + Vec3(17.3, 5.1, 9.7), m.seed + 7);
  }
  const double blend = std::clamp((coarse - 0.38) * 4.0, 0.0, 1.0);
  const Vec3 base = m.colour + (m.pattern - m.colour) * blend;
  if (detail == 1.0)
    return base * (0.82 + 0.36 * fine);  // the images every earlier test and figure used
  return base * (1.0 - 0.18 * detail + 0.36 * detail * fine);
}

// --------------------------------------------------------------- primitives

enum class Kind { kBox, kCylinder, kSphere, kQuad };

struct Primitive {
  Kind kind = Kind::kBox;
  Vec3 half = Vec3::Zero();  // half extents (box, quad x/y), (r, r, h/2) cylinder, (r,r,r) sphere
  Eigen::Matrix3d part_from_table;  // rotation R^T
  Vec3 part_origin_in_table;        // centre c
  Eigen::Isometry3d texture_from_table = Eigen::Isometry3d::Identity();
  std::uint16_t id = 0;
  int material = 0;
  Eigen::AlignedBox3d bounds_table;  // world bounds for screen rects
};

// Ray o + t d (part frame) against a primitive; returns t (kInf for a miss) and the part-frame
// normal.
inline double intersect(const Primitive& p, const Vec3& o, const Vec3& d, Vec3& n) {
  constexpr double kEps = 1e-9;
  switch (p.kind) {
    case Kind::kBox: {
      double t0 = -kInf, t1 = kInf;
      int axis = 0;
      double sign = 1;
      for (int a = 0; a < 3; ++a) {
        if (std::abs(d[a]) < 1e-15) {
          if (std::abs(o[a]) > p.half[a]) return kInf;
          continue;
        }
        const double inv = 1.0 / d[a];
        double ta = (-p.half[a] - o[a]) * inv, tb = (p.half[a] - o[a]) * inv;
        double s = -1;
        if (ta > tb) {
          std::swap(ta, tb);
          s = 1;
        }
        if (ta > t0) {
          t0 = ta;
          axis = a;
          sign = s;
        }
        t1 = std::min(t1, tb);
        if (t0 > t1) return kInf;
      }
      if (t0 <= kEps) return kInf;
      n = Vec3::Zero();
      n[axis] = sign;
      return t0;
    }
    case Kind::kSphere: {
      const double r = p.half.x();
      const double a = d.squaredNorm(), b = o.dot(d), c = o.squaredNorm() - r * r;
      const double disc = b * b - a * c;
      if (disc < 0) return kInf;
      const double t = (-b - std::sqrt(disc)) / a;
      if (t <= kEps) return kInf;
      n = (o + t * d) / r;
      return t;
    }
    case Kind::kCylinder: {
      const double r = p.half.x(), h = p.half.z();
      double best = kInf;
      const double a = d.x() * d.x() + d.y() * d.y();
      if (a > 1e-18) {
        const double b = o.x() * d.x() + o.y() * d.y(), c = o.x() * o.x() + o.y() * o.y() - r * r;
        const double disc = b * b - a * c;
        if (disc >= 0) {
          const double t = (-b - std::sqrt(disc)) / a;
          const double z = o.z() + t * d.z();
          if (t > kEps && std::abs(z) <= h) {
            best = t;
            n = Vec3((o.x() + t * d.x()) / r, (o.y() + t * d.y()) / r, 0);
          }
        }
      }
      if (std::abs(d.z()) > 1e-15) {
        const double cap = d.z() < 0 ? h : -h;  // the cap facing the ray
        const double t = (cap - o.z()) / d.z();
        if (t > kEps && t < best) {
          const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
          if (x * x + y * y <= r * r) {
            best = t;
            n = Vec3(0, 0, cap > 0 ? 1 : -1);
          }
        }
      }
      return best;
    }
    case Kind::kQuad: {
      if (std::abs(d.z()) < 1e-15) return kInf;
      const double t = -o.z() / d.z();
      if (t <= kEps) return kInf;
      const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
      if (std::abs(x) > p.half.x() || std::abs(y) > p.half.y()) return kInf;
      n = Vec3(0, 0, d.z() < 0 ? 1 : -1);  // two-sided
      return t;
    }
  }
  return kInf;
}

Primitive make_primitive(Kind kind, const Vec3& half, const Eigen::Isometry3d& table_from_part,
                         const Eigen::Isometry3d& table_from_texture, std::uint16_t id,
                         int material) {
  Primitive p;
  p.kind = kind;
  p.half = half;
  p.part_from_table = table_from_part.linear().transpose();
  p.part_origin_in_table = table_from_part.translation();
  p.texture_from_table = table_from_texture.inverse();
  p.id = id;
  p.material = material;
  const Vec3 hb = kind == Kind::kQuad ? Vec3(half.x(), half.y(), 0) : half;
  for (int c = 0; c < 8; ++c) {
    p.bounds_table.extend(table_from_part * Vec3((c & 1) ? hb.x() : -hb.x(),
                                                 (c & 2) ? hb.y() : -hb.y(),
                                                 (c & 4) ? hb.z() : -hb.z()));
  }
  return p;
}

Kind kind_of(api::Shape s) {
  switch (s) {
    case api::Shape::kBox:
      return Kind::kBox;
    case api::Shape::kCylinder:
      return Kind::kCylinder;
    case api::Shape::kSphere:
      return Kind::kSphere;
  }
  return Kind::kBox;
}

// ------------------------------------------------------------- camera noise

// Fast Gaussian-ish noise: a table of standard normal samples indexed by a xorshift stream.
struct NoiseTable {
  std::vector<float> v;
  NoiseTable() : v(1 << 16) {
    std::uint64_t s = 0x1234567ULL;
    for (std::size_t i = 0; i < v.size(); i += 2) {
      // Box-Muller from two uniforms of a splitmix stream.
      const auto next = [&s]() {
        s += 0x9E3779B97F4A7C15ULL;
        std::uint64_t z = s;
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
        return static_cast<double>((z ^ (z >> 31)) >> 11) * (1.0 / 9007199254740992.0);
      };
      const double u1 = std::max(next(), 1e-12), u2 = next();
      const double r = std::sqrt(-2 * std::log(u1));
      v[i] = static_cast<float>(r * std::cos(2 * M_PI * u2));
      v[i + 1] = static_cast<float>(r * std::sin(2 * M_PI * u2));
    }
  }
};

const NoiseTable& noise_table() {
  static const NoiseTable kTable;
  return kTable;
}

struct View {
  api::PinholeCamera cam;
  Eigen::Isometry3d table_from_cam;
};

}  // namespace

struct StereoRenderer::Impl {
  api::StereoRig rig;
  api::ObjectCatalog catalog;
  RenderOptions options;
  std::vector<Material> object_materials;
  Vec3 light;

  // Per view scratch, allocated per call (render is const and thread-safe).
  struct Buffers {
    std::vector<double> t;
    std::vector<std::int32_t> prim;
    std::vector<Vec3> normal;
  };

  void build(const Scene& scene, std::vector<Primitive>& prims, std::vector<Material>& mats,
             double& floor_z, bool& floor) const;
  void render_view(const View& view, const std::vector<Primitive>& prims,
                   const std::vector<Material>& mats, bool floor, double floor_z,
                   std::uint64_t noise_seed, double gain, double offset, api::ImageRgb8& colour,
                   api::DepthImage* depth, api::LabelImage* ids) const;
};

void StereoRenderer::Impl::build(const Scene& scene, std::vector<Primitive>& prims,
                                 std::vector<Material>& mats, double& floor_z, bool& floor) const {
  prims.clear();
  mats.clear();
  mats.push_back({});  // 0: backdrop (unused)
  floor = scene.table_visible;
  floor_z = -scene.table.height_m;
  Material table;
  table.colour = Vec3(0.55, 0.38, 0.22);
  table.pattern = Vec3(0.78, 0.6, 0.4);
  table.scale = 0.012;
  table.seed = 101;
  table.planar = true;    // the sides of the top show stripes, which is fine
  mats.push_back(table);  // 1
  Material floor_m;
  floor_m.colour = Vec3(0.35, 0.35, 0.38);
  floor_m.pattern = Vec3(0.55, 0.55, 0.55);
  floor_m.scale = 0.03;
  floor_m.seed = 202;
  floor_m.planar = true;
  mats.push_back(floor_m);  // 2
  Material skin;
  skin.colour = Vec3(0.85, 0.62, 0.5);
  skin.pattern = Vec3(0.7, 0.48, 0.38);
  skin.scale = 0.01;
  skin.seed = 303;
  mats.push_back(skin);  // 3
  const int first_object_material = static_cast<int>(mats.size());
  for (const auto& m : object_materials) mats.push_back(m);

  if (scene.table_visible) {
    Eigen::Isometry3d top = Eigen::Isometry3d::Identity();
    top.translation() = Vec3(0, 0, -scene.table.thickness_m / 2);
    prims.push_back(make_primitive(
        Kind::kBox,
        Vec3(scene.table.size_x_m / 2, scene.table.size_y_m / 2, scene.table.thickness_m / 2), top,
        Eigen::Isometry3d::Identity(), kTableId, 1));
  }
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const auto& po = scene.objects[i];
    if (po.model >= catalog.objects.size()) {
      throw api::InputError(
          "scene.objects[" + std::to_string(i) + "].model", std::to_string(po.model),
          "no such object in the catalogue of " + std::to_string(catalog.objects.size()));
    }
    const auto& model = catalog.objects[po.model];
    const auto id = static_cast<std::uint16_t>(kFirstObjectId + i);
    for (const auto& part : model.parts) {
      prims.push_back(make_primitive(kind_of(part.shape), part.size / 2, po.pose * part.pose,
                                     po.pose, id,
                                     first_object_material + static_cast<int>(po.model)));
    }
  }
  if (scene.occluder) {
    const Occluder& oc = *scene.occluder;
    Vec3 dir = oc.hand - oc.elbow;
    const double len = dir.norm();
    if (len > 1e-6) {
      dir /= len;
      const Vec3 wrist = oc.hand - 0.055 * dir;
      // Forearm: cylinder from elbow to wrist, axis along dir.
      Eigen::Isometry3d arm = Eigen::Isometry3d::Identity();
      arm.linear() = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), dir).toRotationMatrix();
      arm.translation() = (oc.elbow + wrist) / 2;
      prims.push_back(make_primitive(
          Kind::kCylinder,
          Vec3(oc.forearm_radius_m, oc.forearm_radius_m, (wrist - oc.elbow).norm() / 2), arm, arm,
          kOccluderId, 3));
      // Hand: flat box along dir, palm down (its thin axis as close to z as dir allows).
      Vec3 side = dir.cross(Vec3::UnitZ());
      if (side.norm() < 1e-6) side = Vec3::UnitX();
      side.normalize();
      const Vec3 up = side.cross(dir);
      Eigen::Isometry3d hand = Eigen::Isometry3d::Identity();
      hand.linear().col(0) = dir;
      hand.linear().col(1) = side;
      hand.linear().col(2) = up;
      hand.translation() = oc.hand;
      prims.push_back(
          make_primitive(Kind::kBox, Vec3(0.055, 0.045, 0.016), hand, hand, kOccluderId, 3));
    }
  }
  if (scene.chessboard) {
    const Chessboard& b = *scene.chessboard;
    Material m;
    m.chessboard = true;
    m.square = b.square_m;
    m.cols = b.cols;
    m.rows = b.rows;
    mats.push_back(m);
    Eigen::Isometry3d centre = b.pose;
    centre.translation() =
        b.pose * Vec3((b.cols - 1) * b.square_m / 2, (b.rows - 1) * b.square_m / 2, 0);
    prims.push_back(make_primitive(
        Kind::kQuad, Vec3((b.cols + 3) * b.square_m / 2, (b.rows + 3) * b.square_m / 2, 0), centre,
        b.pose, kChessboardId, static_cast<int>(mats.size()) - 1));
  }
}

void StereoRenderer::Impl::render_view(const View& view, const std::vector<Primitive>& prims,
                                       const std::vector<Material>& mats, bool floor,
                                       double floor_z, std::uint64_t noise_seed, double gain,
                                       double offset, api::ImageRgb8& colour,
                                       api::DepthImage* depth, api::LabelImage* ids) const {
  const int ss = options.supersample;
  const int w = view.cam.width, h = view.cam.height;
  const int sw = w * ss, sh = h * ss;
  // Sub-pixel camera: sub-pixel (U, V) = centre of its part of pixel (u, v).
  const double fx = view.cam.fx * ss, fy = view.cam.fy * ss;
  const double cx = ss * (view.cam.cx + 0.5) - 0.5, cy = ss * (view.cam.cy + 0.5) - 0.5;
  const Eigen::Matrix3d rot = view.table_from_cam.linear();
  const Vec3 origin = view.table_from_cam.translation();
  // Ray direction for sub-pixel (U, V): d0 + U du + V dv, z component 1 in the camera frame, so t
  // is the depth.
  const Vec3 du = rot.col(0) / fx, dv = rot.col(1) / fy;
  const Vec3 d0 = rot.col(2) - cx * du - cy * dv;

  const std::size_t n = static_cast<std::size_t>(sw) * static_cast<std::size_t>(sh);
  thread_local Buffers buf;
  buf.t.assign(n, kInf);
  buf.prim.assign(n, -1);  // -1 nothing, -2 floor, >= 0 primitive
  buf.normal.resize(n);

  if (floor) {
    for (int V = 0; V < sh; ++V) {
      for (int U = 0; U < sw; ++U) {
        const Vec3 d = d0 + U * du + V * dv;
        if (d.z() < -1e-12) {
          const std::size_t i = static_cast<std::size_t>(V) * static_cast<std::size_t>(sw) +
                                static_cast<std::size_t>(U);
          buf.t[i] = (floor_z - origin.z()) / d.z();
          buf.prim[i] = -2;
        }
      }
    }
  }
  const Eigen::Isometry3d cam_from_table = view.table_from_cam.inverse();
  for (std::size_t k = 0; k < prims.size(); ++k) {
    const Primitive& p = prims[k];
    // Screen rectangle of the primitive's bounds.
    int u0 = 0, u1 = sw - 1, v0 = 0, v1 = sh - 1;
    bool all_front = true;
    double umin = kInf, umax = -kInf, vmin = kInf, vmax = -kInf;
    for (int c = 0; c < 8 && all_front; ++c) {
      const Vec3 corner((c & 1) ? p.bounds_table.max().x() : p.bounds_table.min().x(),
                        (c & 2) ? p.bounds_table.max().y() : p.bounds_table.min().y(),
                        (c & 4) ? p.bounds_table.max().z() : p.bounds_table.min().z());
      const Vec3 q = cam_from_table * corner;
      if (q.z() < 1e-3) {
        all_front = false;
        break;
      }
      const double U = fx * q.x() / q.z() + cx, V = fy * q.y() / q.z() + cy;
      umin = std::min(umin, U);
      umax = std::max(umax, U);
      vmin = std::min(vmin, V);
      vmax = std::max(vmax, V);
    }
    if (all_front && options.screen_bounds) {
      if (umax < 0 || vmax < 0 || umin > sw - 1 || vmin > sh - 1) continue;
      u0 = std::max(0, static_cast<int>(std::floor(umin)) - 1);
      u1 = std::min(sw - 1, static_cast<int>(std::ceil(umax)) + 1);
      v0 = std::max(0, static_cast<int>(std::floor(vmin)) - 1);
      v1 = std::min(sh - 1, static_cast<int>(std::ceil(vmax)) + 1);
    }
    const Vec3 o = p.part_from_table * (origin - p.part_origin_in_table);
    const Vec3 pd0 = p.part_from_table * d0, pdu = p.part_from_table * du,
               pdv = p.part_from_table * dv;
    const Eigen::Matrix3d to_table = p.part_from_table.transpose();
    for (int V = v0; V <= v1; ++V) {
      const Vec3 row = pd0 + V * pdv;
      for (int U = u0; U <= u1; ++U) {
        Vec3 nrm;
        const double t = intersect(p, o, row + U * pdu, nrm);
        const std::size_t i = static_cast<std::size_t>(V) * static_cast<std::size_t>(sw) +
                              static_cast<std::size_t>(U);
        if (t < buf.t[i]) {
          buf.t[i] = t;
          buf.prim[i] = static_cast<std::int32_t>(k);
          buf.normal[i] = to_table * nrm;
        }
      }
    }
  }

  // Shading, noise, box filter.
  colour.width = w;
  colour.height = h;
  colour.channels = 3;
  colour.data.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3);
  if (depth != nullptr) *depth = api::DepthImage(w, h, 1, kNaN);
  if (ids != nullptr) *ids = api::LabelImage(w, h, 1, kNothingId);
  const NoiseTable& nt = noise_table();
  std::uint64_t rs = noise_seed * 0x9E3779B97F4A7C15ULL + 0xABCDEF;
  const auto next_noise = [&rs, &nt]() {
    rs ^= rs << 13;
    rs ^= rs >> 7;
    rs ^= rs << 17;
    return nt.v[static_cast<std::size_t>(rs >> 48)];
  };
  const double sigma = options.add_noise ? options.noise.sigma : 0.0;
  const double amb = options.ambient;
  const Vec3 backdrop(0.45, 0.45, 0.47);
  const int centre = ss / 2;
  const double inv_ss2 = 1.0 / (ss * ss);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      Vec3 acc = Vec3::Zero();
      for (int sy = 0; sy < ss; ++sy) {
        for (int sx = 0; sx < ss; ++sx) {
          const int U = u * ss + sx, V = v * ss + sy;
          const std::size_t i = static_cast<std::size_t>(V) * static_cast<std::size_t>(sw) +
                                static_cast<std::size_t>(U);
          const std::int32_t pi = buf.prim[i];
          Vec3 c;
          if (pi == -1) {
            c = backdrop;
          } else {
            const Vec3 hit = origin + buf.t[i] * (d0 + U * du + V * dv);
            Vec3 nrm;
            const Material* m = nullptr;
            Vec3 tp;
            if (pi == -2) {
              nrm = Vec3::UnitZ();
              m = &mats[2];
              tp = hit;
            } else {
              const Primitive& p = prims[static_cast<std::size_t>(pi)];
              nrm = buf.normal[i];
              m = &mats[static_cast<std::size_t>(p.material)];
              tp = p.texture_from_table * hit;
            }
            const double lambert = std::abs(nrm.dot(light));  // two-sided surfaces (chessboard)
            c = albedo(*m, tp, options.texture_detail) * (amb + (1 - amb) * lambert);
          }
          acc += c;
          if (sx == centre && sy == centre) {
            if (depth != nullptr && pi != -1) depth->at(u, v) = static_cast<float>(buf.t[i]);
            if (ids != nullptr) {
              ids->at(u, v) = pi == -1   ? kNothingId
                              : pi == -2 ? kFloorId
                                         : prims[static_cast<std::size_t>(pi)].id;
            }
          }
        }
      }
      acc *= inv_ss2 * 255.0 * gain;
      std::uint8_t* px = &colour.at(u, v);
      for (int ch = 0; ch < 3; ++ch) {
        double val = acc[ch] + offset;
        if (sigma > 0) val += sigma * next_noise();
        px[ch] = static_cast<std::uint8_t>(std::clamp(std::lround(val), 0L, 255L));
      }
    }
  }
}

StereoRenderer::StereoRenderer(api::StereoRig rig, api::ObjectCatalog catalog,
                               const RenderOptions& options)
    : impl_(std::make_unique<Impl>()) {
  for (const auto* cam : {&rig.left, &rig.right}) {
    const std::string which = cam == &rig.left ? "rig.left" : "rig.right";
    if (cam->width <= 0 || cam->height <= 0) {
      throw api::InputError(which + ".width",
                            std::to_string(cam->width) + "x" + std::to_string(cam->height),
                            "image size must be positive");
    }
    if (!(cam->fx > 0) || !(cam->fy > 0))
      throw api::InputError(which + ".fx", std::to_string(cam->fx),
                            "focal lengths must be positive");
  }
  if (options.supersample < 1 || options.supersample > 7) {
    throw api::InputError("options.supersample", std::to_string(options.supersample),
                          "must be 1-7");
  }
  impl_->rig = std::move(rig);
  impl_->catalog = std::move(catalog);
  impl_->options = options;
  impl_->light = options.light.normalized();
  std::uint32_t seed = 1000;
  for (const auto& m : impl_->catalog.objects) {
    Material mat;
    mat.colour = to_unit(m.colour);
    mat.pattern = to_unit(m.pattern_colour);
    mat.scale = m.pattern_scale_m;
    mat.seed = seed++;
    impl_->object_materials.push_back(mat);
  }
}

StereoRenderer::~StereoRenderer() = default;
StereoRenderer::StereoRenderer(StereoRenderer&&) noexcept = default;
StereoRenderer& StereoRenderer::operator=(StereoRenderer&&) noexcept = default;

StereoFrame StereoRenderer::render(const Scene& scene, std::uint64_t noise_seed) const {
  StereoFrame f;
  render(scene, noise_seed, f);
  return f;
}

void StereoRenderer::render(const Scene& scene, std::uint64_t noise_seed, StereoFrame& out) const {
  std::vector<Primitive> prims;
  std::vector<Material> mats;
  double floor_z = 0;
  bool floor = false;
  impl_->build(scene, prims, mats, floor_z, floor);
  const View left{impl_->rig.left, impl_->rig.table_from_left};
  const View right{impl_->rig.right, impl_->rig.table_from_left * impl_->rig.left_from_right};
  const auto& nz = impl_->options.noise;
  const bool noisy = impl_->options.add_noise;
  const auto right_view = [&] {
    impl_->render_view(right, prims, mats, floor, floor_z, noise_seed * 2 + 2,
                       noisy ? nz.right_gain : 1.0, noisy ? nz.right_offset : 0.0, out.right,
                       impl_->options.right_truth ? &out.right_depth : nullptr,
                       impl_->options.right_truth ? &out.right_ids : nullptr);
  };
  std::thread second;
  if (impl_->options.threads >= 2) second = std::thread(right_view);
  impl_->render_view(left, prims, mats, floor, floor_z, noise_seed * 2 + 1, 1.0, 0.0, out.left,
                     &out.depth, &out.ids);
  if (second.joinable()) {
    second.join();
  } else {
    right_view();
  }
  out.objects.clear();
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    out.objects.push_back({static_cast<std::uint16_t>(kFirstObjectId + i),
                           impl_->catalog.objects[scene.objects[i].model].name,
                           scene.objects[i].pose});
  }
  if (scene.occluder) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.translation() = scene.occluder->hand;
    out.objects.push_back({kOccluderId, "hand", t});
  }
}

const api::StereoRig& StereoRenderer::rig() const noexcept { return impl_->rig; }
const api::ObjectCatalog& StereoRenderer::catalog() const noexcept { return impl_->catalog; }
const RenderOptions& StereoRenderer::options() const noexcept { return impl_->options; }

}  // namespace pbd::sim
