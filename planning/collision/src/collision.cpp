#include "pbd/planning/collision/collision.hpp"

#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "pbd/planning/error/error.hpp"
#include "pbd/planning/robot/kinematics.hpp"

namespace pbd::planning {
std::string to_string(const Contact& c) { return c.first + " and " + c.second; }

namespace {

enum class BodyKind { kLink, kAttached, kObject, kTable, kOctomap };

// The sphere model (VAMP-style): every robot body (link primitive or held
// object) is covered by at most kMaxSpheres spheres, generated once from its
// primitive, that hold all of it. A sphere's distance to a box, cylinder or
// sphere has a closed form, so the union's distance to a fixed body is
// exact and only ever smaller than the body's own: sphere-free is
// collision-free, and a sphere clearance is a true lower bound. The spheres
// overhang a shape by up to about a centimetre at box edges and cylinder
// caps, so against a fixed primitive the bound from its face planes is
// taken too (exact where the nearest points are on a face); where neither
// tells, FCL decides.
constexpr int kMaxSpheres = 64;
// Most robot bodies (link primitives and held objects) and joint variables
// a checker takes: compile() sorts pairs by keys of four 16-bit indices.
constexpr std::size_t kMaxMoving = 0xffff;
// How far a long cylinder's spheres may reach beyond its side (m).
constexpr double kCoverTolerance = 0.003;
// Distance bounds (spheres, planes) at least this large are taken as they
// are; smaller ones are measured with FCL, so that the overhang of the
// cover never makes a near miss look like contact, nor makes certified
// motions step needlessly short next to an obstacle (m).
constexpr double kTrust = 0.004;

// Sphere centres (3 x n, one row per axis: structure of arrays, so that
// Eigen vectorises along the spheres) and radii, in fixed-capacity storage:
// queries never allocate.
using Centres = Eigen::Array<double, 3, Eigen::Dynamic, Eigen::RowMajor, 3, kMaxSpheres>;
using Row = Eigen::Array<double, 1, Eigen::Dynamic, Eigen::RowMajor, 1, kMaxSpheres>;

struct Spheres {
  Centres centres;  // shape frame
  Row radii;
  Row outside;  // 0 where the centre lies in the shape, +inf where not
};

// Cells of a grid over the box [-h, h] (cells about `edge` long, at most
// kMaxSpheres of them), each in the sphere through its corners, where
// `keep(centre, half)` says the cell meets the shape.
template <class Keep>
void cover_grid(const Eigen::Vector3d& h, double edge, Keep&& keep,
                std::vector<Eigen::Vector4d>& out) {
  Eigen::Array3i n;
  for (;; edge *= 1.25) {
    for (int i = 0; i < 3; ++i)
      n[i] = std::max(1, static_cast<int>(std::ceil(2 * h[i] / edge - 1e-9)));
    if (n.prod() <= kMaxSpheres) break;
  }
  const Eigen::Vector3d a = h.array() / n.cast<double>();
  for (int i = 0; i < n[0]; ++i)
    for (int j = 0; j < n[1]; ++j)
      for (int k = 0; k < n[2]; ++k) {
        const Eigen::Vector3d c =
            -h + Eigen::Vector3d((2 * i + 1) * a.x(), (2 * j + 1) * a.y(), (2 * k + 1) * a.z());
        if (keep(c, a)) out.emplace_back(c.x(), c.y(), c.z(), a.norm());
      }
}

Spheres cover(const Shape& s) {
  std::vector<Eigen::Vector4d> out;  // centre, radius
  const Eigen::Vector3d h = s.half_extents();
  switch (s.type) {
    case Shape::Type::kSphere:
      out.emplace_back(0, 0, 0, s.size.x());
      break;
    case Shape::Type::kCylinder: {
      const double r = s.size.x();
      if (2 * h.z() >= r) {
        // Long: spheres on the axis, each through the rims of its slice.
        const double most = std::sqrt((r + kCoverTolerance) * (r + kCoverTolerance) - r * r);
        const int k = std::clamp(static_cast<int>(std::ceil(h.z() / most)), 1, kMaxSpheres);
        const double p = h.z() / k;
        for (int i = 0; i < k; ++i)
          out.emplace_back(0, 0, -h.z() + (2 * i + 1) * p, std::hypot(r, p));
      } else {
        // Flat (a disc): one layer of square cells, those that meet the disc.
        cover_grid(
            h, std::max(2 * h.z(), 0.01),
            [r](const Eigen::Vector3d& c, const Eigen::Vector3d& a) {
              const double dx = std::max(std::abs(c.x()) - a.x(), 0.0),
                           dy = std::max(std::abs(c.y()) - a.y(), 0.0);
              return dx * dx + dy * dy < r * r;
            },
            out);
      }
      break;
    }
    case Shape::Type::kBox:
      cover_grid(
          h, std::clamp(h.minCoeff(), 0.01, 0.04),
          [](const Eigen::Vector3d&, const Eigen::Vector3d&) { return true; }, out);
      break;
  }
  Spheres sp;
  const auto n = static_cast<Eigen::Index>(out.size());
  sp.centres.resize(3, n);
  sp.radii.resize(n);
  sp.outside.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d c = out[static_cast<std::size_t>(i)].head<3>();
    sp.centres.col(i) = c;
    sp.radii[i] = out[static_cast<std::size_t>(i)].w();
    const bool in = s.type != Shape::Type::kCylinder || std::hypot(c.x(), c.y()) <= s.size.x();
    sp.outside[i] = in ? 0.0 : std::numeric_limits<double>::infinity();
  }
  return sp;
}

// One collision primitive (or the octomap) with the link it moves with.
struct Body {
  BodyKind kind = BodyKind::kLink;
  std::string name;    // for contacts: "link right_link5", "object cup", ...
  std::string object;  // scene object name (kObject, kAttached)
  int link = -1;       // robot link it moves with; -1: fixed in the world
  Eigen::Isometry3d offset = Eigen::Isometry3d::Identity();  // in the link frame, or the world pose
  std::unique_ptr<fcl::CollisionObjectd>
      fcl;                 // primitives: made when FCL is first asked (sync_fcl())
  bool primitive = false;  // `shape` holds its geometry (all but the octomap)
  Shape shape;
  double radius =
      std::numeric_limits<double>::infinity();       // bounding sphere about the shape origin
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // of the sphere, root frame
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(),
                  hi = Eigen::Vector3d::Zero();  // world AABB (fixed bodies)
  std::vector<int> touch_links;                  // kAttached
  std::shared_ptr<const Spheres> cover;          // robot bodies, shape frame (shared by copies)
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // of the shape, root frame
  Eigen::Isometry3d to_shape =
      Eigen::Isometry3d::Identity();  // root frame -> shape frame (fixed bodies)
  // A moving body's pose is found only once a query looks past its
  // bounding sphere: until then `pose` is stale and is `*node * in_node`.
  const Eigen::Isometry3d* node = nullptr;
  Eigen::Isometry3d in_node = Eigen::Isometry3d::Identity();
  bool pose_stale = false;
  bool fcl_stale = false;  // `fcl` not yet moved to `pose`
  bool fixed = true;       // not moved by the current query's variables: culled by lo/hi
  [[nodiscard]] bool robot() const noexcept {
    return kind == BodyKind::kLink || kind == BodyKind::kAttached;
  }
};

// Whether the world AABBs of two fixed bodies are apart (then they cannot touch).
bool boxes_apart(const Body& a, const Body& b) {
  return (a.lo.array() > b.hi.array()).any() || (b.lo.array() > a.hi.array()).any();
}

std::shared_ptr<fcl::CollisionGeometryd> make_geometry(const Shape& s) {
  switch (s.type) {
    case Shape::Type::kBox:
      return std::make_shared<fcl::Boxd>(s.size.x(), s.size.y(), s.size.z());
    case Shape::Type::kCylinder:
      return std::make_shared<fcl::Cylinderd>(s.size.x(), s.size.y());
    case Shape::Type::kSphere:
      return std::make_shared<fcl::Sphered>(s.size.x());
  }
  return nullptr;
}

// Moves a robot body to `pose` (of its shape); its FCL object follows only
// when FCL is asked about it.
void pose_body(Body& b, const Eigen::Isometry3d& pose) {
  b.pose = pose;
  b.centre = b.pose.translation();
  b.pose_stale = false;
  b.fcl_stale = true;
}

// The body's pose, once a query needs more than its bounding sphere.
Body& with_pose(Body& b) {
  if (b.pose_stale) pose_body(b, *b.node * b.in_node);
  return b;
}

// A primitive's FCL object is made when FCL is first asked about it: most
// bodies of a checker are settled by their spheres and face planes on every
// query, and a checker is made (and its robot part copied) per request.
void sync_fcl(Body& b) {
  with_pose(b);
  if (!b.fcl) {
    b.fcl =
        std::make_unique<fcl::CollisionObjectd>(make_geometry(b.shape), fcl::Transform3d(b.pose));
    b.fcl_stale = false;
    return;
  }
  if (!b.fcl_stale) return;
  b.fcl->setTransform(fcl::Transform3d(b.pose));
  b.fcl_stale = false;
}

// Half the extent along each root-frame axis of primitive `s` turned by `R`
// (exact: a box's corners, a cylinder's rims), with a nanometre to spare
// for rounding.
Eigen::Vector3d turned_half_extents(const Shape& s, const Eigen::Matrix3d& R) {
  Eigen::Vector3d h = Eigen::Vector3d::Zero();
  switch (s.type) {
    case Shape::Type::kBox:
      h = R.cwiseAbs() * s.half_extents();
      break;
    case Shape::Type::kCylinder:
      for (int i = 0; i < 3; ++i)
        h[i] = std::abs(R(i, 2)) * s.size.y() / 2 +
               s.size.x() * std::sqrt(std::max(0.0, 1 - R(i, 2) * R(i, 2)));
      break;
    case Shape::Type::kSphere:
      h.setConstant(s.size.x());
      break;
  }
  return h.array() + 1e-9;
}

// Fixed from now on at `pose`: culled by its world AABB, measured exactly
// as a primitive.
void set_fixed(Body& b, const Eigen::Isometry3d& pose) {
  b.pose = pose;
  b.pose_stale = false;
  b.fcl_stale = true;
  if (b.primitive) {
    const Eigen::Vector3d h = turned_half_extents(b.shape, pose.linear());
    b.lo = pose.translation() - h;
    b.hi = pose.translation() + h;
  } else {
    sync_fcl(b);
    b.fcl->computeAABB();
    b.lo = b.fcl->getAABB().min_;
    b.hi = b.fcl->getAABB().max_;
  }
  b.centre = pose.translation();
  b.to_shape = pose.inverse();
  b.fixed = true;
}

Body make_body(BodyKind kind, std::string name, int link, const Shape& shape,
               const Eigen::Isometry3d& offset) {
  Body b;
  b.kind = kind;
  b.name = std::move(name);
  b.link = link;
  b.offset = offset;
  b.primitive = true;
  b.shape = shape;
  b.radius = shape.bounding_radius();
  if (b.robot()) b.cover = std::make_shared<const Spheres>(cover(shape));
  b.pose = offset;
  b.fcl_stale = true;
  if (link < 0) set_fixed(b, offset);
  return b;
}

// A copy of robot link body `b` with the same sphere cover; its own FCL
// object (and geometry: FCL's objects update their geometry's bounds) is
// made if FCL is asked about it.
Body copy_body(const Body& b) {
  Body c;
  c.kind = b.kind;
  c.name = b.name;
  c.object = b.object;
  c.link = b.link;
  c.offset = b.offset;
  c.primitive = b.primitive;
  c.shape = b.shape;
  c.radius = b.radius;
  c.centre = b.centre;
  c.lo = b.lo;
  c.hi = b.hi;
  c.touch_links = b.touch_links;
  c.cover = b.cover;
  c.pose = b.pose;
  c.to_shape = b.to_shape;
  c.fixed = b.fixed;
  c.fcl_stale = true;
  return c;
}

// One body per collision primitive of the robot's links.
std::vector<Body> make_link_bodies(const RobotModel& model) {
  std::vector<Body> bodies;
  for (std::size_t l = 0; l < model.links().size(); ++l)
    for (const auto& g : model.links()[l].collision)
      bodies.push_back(make_body(BodyKind::kLink, "link " + model.links()[l].name,
                                 static_cast<int>(l), g.shape, g.origin));
  return bodies;
}

// The scene's bodies (held objects, table, objects, octomap) after `bodies`.
void add_scene_bodies(const Scene& scene, std::vector<Body>& bodies) {
  for (const auto& a : scene.attached()) {
    Body b = make_body(BodyKind::kAttached, "attached " + a.object.name, a.link, a.object.shape,
                       a.object.pose);
    b.object = a.object.name;
    b.touch_links = a.touch_links;
    bodies.push_back(std::move(b));
  }
  if (scene.table()) {
    const Table& t = *scene.table();
    bodies.push_back(make_body(BodyKind::kTable, "table", -1,
                               Shape::box(t.size.x(), t.size.y(), t.thickness),
                               t.pose * Eigen::Translation3d(0, 0, -t.thickness / 2)));
  }
  for (const auto& o : scene.objects()) {
    Body b = make_body(BodyKind::kObject, "object " + o.name, -1, o.shape, o.pose);
    b.object = o.name;
    bodies.push_back(std::move(b));
  }
  if (scene.octomap()) {
    Body b;
    b.kind = BodyKind::kOctomap;
    b.name = "octomap";
    b.fcl = std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::OcTreed>(scene.octomap()),
                                                    fcl::Transform3d::Identity());
    set_fixed(b, Eigen::Isometry3d::Identity());
    bodies.push_back(std::move(b));
  }
}

// Whether a pair is ever checked (before allowances and restrictions).
bool pair_checked(const RobotModel& model, const Body& a, const Body& b) {
  if (!a.robot() && !b.robot()) return false;  // the world does not collide with itself
  if (a.robot() && b.robot()) {
    if (a.link == b.link) return false;
    if (a.kind == BodyKind::kLink && b.kind == BodyKind::kLink)
      return !model.collision_disabled(a.link, b.link);
    const Body& held = a.kind == BodyKind::kAttached ? a : b;
    const Body& other = a.kind == BodyKind::kAttached ? b : a;
    return other.kind == BodyKind::kAttached ||
           std::find(held.touch_links.begin(), held.touch_links.end(), other.link) ==
               held.touch_links.end();
  }
  return true;
}

// Distance between two bodies (FCL's GJK), <= 0 when they touch.
double exact_distance(Body& a, Body& b) {
  sync_fcl(a);
  sync_fcl(b);
  fcl::DistanceRequestd request;
  fcl::DistanceResultd result;
  const double d = fcl::distance(a.fcl.get(), b.fcl.get(), request, result);
  return d <= 0 ? -1.0 : d;
}

bool narrow_phase(Body& a, Body& b) {
  sync_fcl(a);
  sync_fcl(b);
  fcl::CollisionRequestd request;  // one contact, no contact details
  fcl::CollisionResultd result;
  fcl::collide(a.fcl.get(), b.fcl.get(), request, result);
  return result.isCollision();
}

// Centres `c` moved by `t`, one row at a time (coefficient-wise: vectorised).
void transform(const Eigen::Isometry3d& t, const Centres& c, Centres& out) {
  const auto& R = t.linear();
  const auto& p = t.translation();
  out.resize(3, c.cols());
  for (int k = 0; k < 3; ++k)
    out.row(k) = R(k, 0) * c.row(0) + R(k, 1) * c.row(1) + R(k, 2) * c.row(2) + p[k];
}

// How deep (m) a sphere centre inside its own body must be inside another
// body for the two to be in contact without asking FCL: well beyond FCL's
// own tolerances, so that both always agree.
constexpr double kDeep = 1e-5;

// What the spheres of a moving body say about it and another body.
struct Fine {
  double lower;  // lower bound on the distance
  bool deep;     // a point of the body is inside the other: certain contact
};

// The spheres of moving body `m` (posed) against primitive `s` (`to_shape`:
// root frame -> shape frame): each centre's exact signed distance to the
// shape, less its radius; the least. A centre that lies in m's own shape
// and inside `s` proves contact.
Fine spheres_to_shape(const Body& m, const Shape& s, const Eigen::Isometry3d& to_shape) {
  Centres p;
  transform(to_shape * m.pose, m.cover->centres, p);
  Row d;
  switch (s.type) {
    case Shape::Type::kBox: {
      const Row qx = p.row(0).abs() - s.size.x() / 2, qy = p.row(1).abs() - s.size.y() / 2,
                qz = p.row(2).abs() - s.size.z() / 2;
      d = (qx.max(0.0).square() + qy.max(0.0).square() + qz.max(0.0).square()).sqrt() +
          qx.max(qy).max(qz).min(0.0);
      break;
    }
    case Shape::Type::kCylinder: {
      const Row radial = (p.row(0).square() + p.row(1).square()).sqrt() - s.size.x();
      const Row axial = p.row(2).abs() - s.size.y() / 2;
      d = (radial.max(0.0).square() + axial.max(0.0).square()).sqrt() + radial.max(axial).min(0.0);
      break;
    }
    case Shape::Type::kSphere:
      d = (p.row(0).square() + p.row(1).square() + p.row(2).square()).sqrt() - s.size.x();
      break;
  }
  return {(d - m.cover->radii).minCoeff(), (d + m.cover->outside).minCoeff() < -kDeep};
}

// Half the width of body `m` along unit direction `n` (root frame).
double half_width(const Body& m, const Eigen::Vector3d& n) {
  const Eigen::Matrix3d& R = m.pose.linear();
  switch (m.shape.type) {
    case Shape::Type::kBox:
      return (m.shape.size.x() * std::abs(n.dot(R.col(0))) +
              m.shape.size.y() * std::abs(n.dot(R.col(1))) +
              m.shape.size.z() * std::abs(n.dot(R.col(2)))) /
             2;
    case Shape::Type::kCylinder: {
      const double along = n.dot(R.col(2));
      return m.shape.size.y() / 2 * std::abs(along) +
             m.shape.size.x() * std::sqrt(std::max(0.0, 1 - along * along));
    }
    case Shape::Type::kSphere:
      return m.shape.size.x();
  }
  return 0;
}

// A lower bound on the distance between moving body `m` and fixed
// primitive `f` from planes that hold f on one side (its faces, and for a
// cylinder the tangent plane facing m): how far all of m lies beyond the
// best of them. Exact where the nearest points are on a face (a held cup
// over the table), where the sphere cover overhangs most.
double plane_bound(const Body& m, const Body& f) {
  const Eigen::Vector3d d = m.pose.translation() - f.pose.translation();
  const Eigen::Matrix3d& F = f.pose.linear();
  switch (f.shape.type) {
    case Shape::Type::kBox: {
      double best = -std::numeric_limits<double>::infinity();
      for (int i = 0; i < 3; ++i)
        best = std::max(best,
                        std::abs(F.col(i).dot(d)) - f.shape.size[i] / 2 - half_width(m, F.col(i)));
      return best;
    }
    case Shape::Type::kCylinder: {
      const Eigen::Vector3d axis = F.col(2);
      const double along = axis.dot(d);
      double best = std::abs(along) - f.shape.size.y() / 2 - half_width(m, axis);
      const Eigen::Vector3d radial = d - along * axis;
      const double r = radial.norm();
      if (r > 1e-9) best = std::max(best, r - f.shape.size.x() - half_width(m, radial / r));
      return best;
    }
    case Shape::Type::kSphere: {
      const double r = d.norm();
      return r > 1e-9 ? r - f.shape.size.x() - half_width(m, d / r) : -f.shape.size.x();
    }
  }
  return -std::numeric_limits<double>::infinity();
}

}  // namespace

struct CollisionChecker::Impl {
  // One joint of the reduced chain: a variable that queries change. The
  // links between two such joints, and the bodies on them, move rigidly
  // with the nearer one, so a query poses only these joints' frames.
  struct Node {
    int parent = -1;  // node; -1: `rel` is from the root frame
    Eigen::Isometry3d rel =
        Eigen::Isometry3d::Identity();  // parent node frame -> this joint at zero
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
    int variable = -1;
    bool prismatic = false;
    // A revolute axis along a frame axis (URDF's usual z): 0, 1, 2 with
    // `sign` +-1, so that a query turns two columns instead of multiplying
    // by a rotation matrix; -1 for any other axis.
    int frame_axis = -1;
    double sign = 1;
  };

  const RobotModel* model = nullptr;
  std::vector<Body> bodies;
  std::vector<std::pair<int, int>> all_pairs;  // every pair ever checked
  std::vector<std::pair<int, int>> allowed;
  std::size_t calls = 0;

  // Compiled by compile() for the variables queries change.
  std::vector<Node> nodes;
  std::vector<Eigen::Isometry3d> node_poses;
  std::vector<int> moving;                       // moving bodies
  std::vector<int> moving_node;                  // their nodes
  std::vector<Eigen::Isometry3d> moving_offset;  // their shape frames in the node frames
  std::vector<int> partners;                     // fixed bodies paired with a moving one
  std::vector<char> mf;                          // checked: [moving * partners + partner]
  std::vector<std::pair<int, int>>
      mm;  // checked pairs of moving bodies (moving indices), by node pair
  // The node pairs of mm: nodes a <= b, their pairs mm[begin, end).
  struct NodePair {
    int a, b;
    std::size_t begin, end;
  };
  std::vector<NodePair> node_pairs;
  std::vector<double> node_fast;                 // per node, the fastest of its bodies (scratch)
  std::vector<std::pair<int, int>> fixed_pairs;  // of two fixed bodies, checked on every query
  // The moving bodies of each node, and a sphere about all of them (centre
  // in the node frame): bounding volumes are culled node by node first.
  std::vector<std::vector<int>> members;
  std::vector<Eigen::Vector3d> node_centre;
  std::vector<double> node_radius;
  // Bounding volumes, structure of arrays: the partners' world boxes and
  // the nodes' sphere centres (root frame), the moving bodies' sphere radii.
  Eigen::ArrayXd lo[3], hi[3], nc[3], mr;
  std::vector<int> near;       // partners near one node, scratch
  std::vector<int> reachable;  // partners near any node's reach, scratch
  // Moving bodies are posed on demand: posed[x] == epoch once they are for
  // this query.
  std::vector<std::uint64_t> posed;
  std::uint64_t epoch = 0;  // 64 bits: a kept checker (planner.cpp) may answer queries without end
  // Per moving body, (variable, lever) for every active variable that
  // moves it, by variable: a step dq of the variable moves no point of the
  // body further than lever * |dq|.
  std::vector<std::vector<std::pair<int, double>>> levers;
  // Per moving body, the node of each of its levers' variables, and each
  // lever's share of the body's speed on the current query (scratch).
  std::vector<std::vector<int>> lever_nodes;
  std::vector<std::vector<double>> lever_speed;
  std::vector<double> axis_gap;  // [node * nodes + ancestor node]: node sphere centre to the
                                 // ancestor's axis (scratch)
  Eigen::ArrayXd ones, speed;    // per moving body, scratch
  // Per moving body, its levers' indices from the root down the chain (by
  // node: nodes are numbered parents first); for time_to_contact (scratch):
  // how fast the levers move the body (any point, any state), and the
  // line bound's terms (line_at == epoch once they are for this query).
  std::vector<std::vector<std::size_t>> lever_order;
  std::vector<double> chain_speed, line_speed, line_accel;
  std::vector<std::uint64_t> line_at;

  bool is_allowed(int i, int j) const {
    return std::find(allowed.begin(), allowed.end(),
                     std::make_pair(std::min(i, j), std::max(i, j))) != allowed.end();
  }

  // Sets up queries that change only the variables marked in `active`, the
  // others staying as in `q0`. With `restricted`, pairs that no active
  // variable can change are dropped, and so are pairs of two bodies moved
  // rigidly together: those go to `dropped` (if given), for a check of q0
  // itself, every body being posed at q0 when this returns.
  void compile(const std::vector<bool>& active, const Eigen::VectorXd& q0, bool restricted,
               std::vector<std::pair<int, int>>* dropped = nullptr) {
    const RobotModel& m = *model;
    LinkPoses poses;
    forward_kinematics(m, q0, poses);
    std::vector<int> anchor(m.links().size(), -1);
    std::vector<Eigen::Isometry3d> at_q0;  // node frames at q0
    nodes.clear();
    for (std::size_t l = 1; l < m.links().size(); ++l) {
      const Joint& j = m.joints()[static_cast<std::size_t>(m.links()[l].parent_joint)];
      const int a = anchor[static_cast<std::size_t>(j.parent_link)];
      if (j.variable < 0 || !active[static_cast<std::size_t>(j.variable)]) {
        anchor[l] = a;
        continue;
      }
      Node n;
      n.parent = a;
      n.rel =
          (a < 0 ? Eigen::Isometry3d::Identity() : at_q0[static_cast<std::size_t>(a)].inverse()) *
          poses[static_cast<std::size_t>(j.parent_link)] * j.origin;
      n.axis = j.axis;
      for (int k = 0; k < 3; ++k)
        if (std::abs(std::abs(j.axis[k]) - 1) < 1e-12) {
          n.frame_axis = k;
          n.sign = j.axis[k] > 0 ? 1 : -1;
        }
      n.variable = j.variable;
      n.prismatic = j.type == JointType::kPrismatic;
      anchor[l] = static_cast<int>(nodes.size());
      nodes.push_back(n);
      at_q0.push_back(poses[l]);
    }
    node_poses = at_q0;
    moving.clear();
    moving_node.clear();
    moving_offset.clear();
    levers.clear();
    lever_nodes.clear();
    lever_order.clear();
    lever_speed.clear();
    std::vector<int> var_node(static_cast<std::size_t>(m.variable_count()), -1);
    for (std::size_t k = 0; k < nodes.size(); ++k)
      var_node[static_cast<std::size_t>(nodes[k].variable)] = static_cast<int>(k);
    axis_gap.assign(nodes.size() * nodes.size(), 0.0);
    std::vector<int> index(bodies.size(), -1);  // moving or partner index
    for (std::size_t i = 0; i < bodies.size(); ++i) {
      Body& b = bodies[i];
      if (b.link < 0) continue;
      const int a = anchor[static_cast<std::size_t>(b.link)];
      const Eigen::Isometry3d pose = poses[static_cast<std::size_t>(b.link)] * b.offset;
      if (a < 0) {
        set_fixed(b, pose);
        continue;
      }
      b.fixed = false;
      index[i] = static_cast<int>(moving.size());
      moving.push_back(static_cast<int>(i));
      moving_node.push_back(a);
      moving_offset.push_back(at_q0[static_cast<std::size_t>(a)].inverse() * pose);
      b.node = &node_poses[static_cast<std::size_t>(a)];
      b.in_node = moving_offset.back();
      pose_body(b, pose);
      std::vector<std::pair<int, double>> lv;
      for (const auto& jl : joint_levers(m, b.link, b.offset.translation().norm() + b.radius))
        if (active[static_cast<std::size_t>(jl.first)]) lv.push_back(jl);
      std::vector<int> ln;
      for (const auto& [var, lever] : lv) ln.push_back(var_node[static_cast<std::size_t>(var)]);
      std::vector<std::size_t> order(lv.size());
      for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
      std::sort(order.begin(), order.end(),
                [&ln](std::size_t u, std::size_t w) { return ln[u] < ln[w]; });
      lever_order.push_back(std::move(order));
      lever_nodes.push_back(std::move(ln));
      lever_speed.emplace_back(lv.size(), 0.0);
      levers.push_back(std::move(lv));
    }
    const std::size_t nm = moving.size();
    partners.clear();
    fixed_pairs.clear();
    std::vector<std::pair<int, int>> mf_pairs;
    mm.clear();
    for (const auto& [i, j] : all_pairs) {
      if (is_allowed(i, j)) continue;
      const Body& a = bodies[static_cast<std::size_t>(i)];
      const Body& b = bodies[static_cast<std::size_t>(j)];
      if (a.fixed && b.fixed) {
        if (!restricted)
          fixed_pairs.emplace_back(i, j);
        else if (dropped)
          dropped->emplace_back(i, j);
      } else if (!a.fixed && !b.fixed) {
        const int x = index[static_cast<std::size_t>(i)], y = index[static_cast<std::size_t>(j)];
        if (restricted &&
            moving_node[static_cast<std::size_t>(x)] == moving_node[static_cast<std::size_t>(y)]) {
          if (dropped) dropped->emplace_back(i, j);
          continue;
        }
        mm.emplace_back(std::min(x, y), std::max(x, y));
      } else {
        const int f = a.fixed ? i : j;
        if (index[static_cast<std::size_t>(f)] < 0) {
          index[static_cast<std::size_t>(f)] = static_cast<int>(partners.size());
          partners.push_back(f);
        }
        mf_pairs.emplace_back(index[static_cast<std::size_t>(a.fixed ? j : i)],
                              index[static_cast<std::size_t>(f)]);
      }
    }
    const std::size_t np = partners.size();
    mf.assign(nm * np, 0);
    for (const auto& [x, y] : mf_pairs)
      mf[static_cast<std::size_t>(x) * np + static_cast<std::size_t>(y)] = 1;
    for (int k = 0; k < 3; ++k) {
      lo[k].resize(static_cast<Eigen::Index>(np));
      hi[k].resize(static_cast<Eigen::Index>(np));
      for (std::size_t p = 0; p < np; ++p) {
        lo[k][static_cast<Eigen::Index>(p)] = bodies[static_cast<std::size_t>(partners[p])].lo[k];
        hi[k][static_cast<Eigen::Index>(p)] = bodies[static_cast<std::size_t>(partners[p])].hi[k];
      }
    }
    mr.resize(static_cast<Eigen::Index>(nm));
    for (std::size_t x = 0; x < nm; ++x)
      mr[static_cast<Eigen::Index>(x)] = bodies[static_cast<std::size_t>(moving[x])].radius;
    // Sorted by (node a, node b, x, y), packed 16 bits each into one key
    // (the constructor keeps both counts within kMaxMoving).
    std::vector<std::uint64_t> keys;
    keys.reserve(mm.size());
    for (const auto& [x, y] : mm) {
      const auto a = static_cast<std::uint64_t>(moving_node[static_cast<std::size_t>(x)]),
                 b = static_cast<std::uint64_t>(moving_node[static_cast<std::size_t>(y)]);
      keys.push_back(std::min(a, b) << 48 | std::max(a, b) << 32 |
                     static_cast<std::uint64_t>(x) << 16 | static_cast<std::uint64_t>(y));
    }
    std::sort(keys.begin(), keys.end());
    node_pairs.clear();
    for (std::size_t i = 0; i < keys.size(); ++i) {
      const auto k = keys[i];
      mm[i] = {static_cast<int>(k >> 16 & 0xffff), static_cast<int>(k & 0xffff)};
      const int a = static_cast<int>(k >> 48), b = static_cast<int>(k >> 32 & 0xffff);
      if (node_pairs.empty() || node_pairs.back().a != a || node_pairs.back().b != b)
        node_pairs.push_back({a, b, i, i});
      node_pairs.back().end = i + 1;
    }
    node_fast.assign(nodes.size(), 0.0);
    members.assign(nodes.size(), {});
    for (std::size_t x = 0; x < nm; ++x)
      members[static_cast<std::size_t>(moving_node[x])].push_back(static_cast<int>(x));
    node_centre.assign(nodes.size(), Eigen::Vector3d::Zero());
    node_radius.assign(nodes.size(), 0.0);
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      if (members[k].empty()) continue;
      Eigen::Vector3d lo_k = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()),
                      hi_k = -lo_k;
      for (const int x : members[k]) {
        const Eigen::Vector3d c = moving_offset[static_cast<std::size_t>(x)].translation();
        lo_k = lo_k.cwiseMin(c);
        hi_k = hi_k.cwiseMax(c);
      }
      node_centre[k] = (lo_k + hi_k) / 2;
      for (const int x : members[k])
        node_radius[k] = std::max(
            node_radius[k],
            (moving_offset[static_cast<std::size_t>(x)].translation() - node_centre[k]).norm() +
                mr[x]);
    }
    for (int k = 0; k < 3; ++k) nc[k].resize(static_cast<Eigen::Index>(nodes.size()));
    posed.assign(nm, epoch);
    chain_speed.assign(nm, 0.0);
    line_speed.assign(nm, 0.0);
    line_accel.assign(nm, 0.0);
    line_at.assign(nm, epoch);
    stale = false;
    ++epoch;
    near.reserve(np);
    reachable.reserve(np);
  }

  // Full checking (every variable may change), compiled when a query
  // comes; `stale` until then.
  bool stale = true;
  void reset() {
    std::vector<bool> all(static_cast<std::size_t>(model->variable_count()), true);
    compile(all, model->default_state(), false);
  }
  void ready() {
    if (stale) reset();
  }

  void pose(const Eigen::VectorXd& q) {
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      const Node& n = nodes[k];
      Eigen::Isometry3d t =
          n.parent < 0 ? n.rel : node_poses[static_cast<std::size_t>(n.parent)] * n.rel;
      if (n.prismatic) {
        t.translation() += t.linear() * (n.axis * q[n.variable]);
      } else if (n.frame_axis >= 0) {
        // R * rotation about frame axis k: the two other columns turn.
        const double a = n.sign * q[n.variable], c = std::cos(a), sn = std::sin(a);
        const int i = (n.frame_axis + 1) % 3, j = (n.frame_axis + 2) % 3;
        const Eigen::Vector3d ci = t.linear().col(i), cj = t.linear().col(j);
        t.linear().col(i) = c * ci + sn * cj;
        t.linear().col(j) = c * cj - sn * ci;
      } else {
        t.linear() = t.linear() * Eigen::AngleAxisd(q[n.variable], n.axis).toRotationMatrix();
      }
      node_poses[k] = t;
    }
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      const Eigen::Vector3d c = node_poses[k] * node_centre[k];
      for (int i = 0; i < 3; ++i) nc[i][static_cast<Eigen::Index>(k)] = c[i];
    }
    ++epoch;
  }

  // Moving body x with its bounding sphere's centre where the query puts
  // it; its pose follows when asked for (with_pose()).
  Body& placed_body(Eigen::Index x) {
    Body& b = bodies[static_cast<std::size_t>(moving[static_cast<std::size_t>(x)])];
    if (posed[static_cast<std::size_t>(x)] != epoch) {
      b.centre = *b.node * b.in_node.translation();
      b.pose_stale = true;
      posed[static_cast<std::size_t>(x)] = epoch;
    }
    return b;
  }

  // What the spheres say about a checked pair; `coarse` is the bounding
  // volumes' bound.
  static Fine fine(Body& a, Body& b, double coarse) {
    with_pose(a);
    with_pose(b);
    if (!a.fixed && !b.fixed) {
      // b's spheres in a's shape frame, against a's own.
      Centres bs;
      transform(a.pose.inverse() * b.pose, b.cover->centres, bs);
      const Centres& as = a.cover->centres;
      double lower = std::numeric_limits<double>::infinity();
      for (Eigen::Index i = 0; i < as.cols(); ++i) {
        const Row d = ((bs.row(0) - as(0, i)).square() + (bs.row(1) - as(1, i)).square() +
                       (bs.row(2) - as(2, i)).square())
                          .sqrt() -
                      b.cover->radii;
        lower = std::min(lower, d.minCoeff() - a.cover->radii[i]);
      }
      const bool deep = lower <= 0 && (spheres_to_shape(a, b.shape, b.pose.inverse()).deep ||
                                       spheres_to_shape(b, a.shape, a.pose.inverse()).deep);
      return {std::max(lower, coarse), deep};
    }
    // The moving one's spheres (of two fixed ones, a robot body's) against
    // the other's shape.
    const bool a_covers = !a.fixed || (b.fixed && a.cover);
    const Body& m = a_covers ? a : b;
    const Body& f = a_covers ? b : a;
    if (!f.primitive) return {coarse, false};
    const Fine r = spheres_to_shape(m, f.shape, f.to_shape);
    return {std::max({r.lower, coarse, plane_bound(m, f)}), r.deep};
  }

  // Calls visit(a, b, coarse, speed, x, y) for every checked pair whose
  // bounding volumes could meet within a stretch t() of the motion
  // parameter (asked again as it shrinks), until visit returns false.
  // Moving body x moves at most speed[x] per unit of the parameter, and a
  // pair closes at most at pair_speed(x, y) (y -1: a fixed body) <=
  // speed[x] + speed[y]. x, y are the moving bodies of the pair (a and b),
  // y -1 for a pair with a fixed one, both -1 for two fixed bodies (coarse
  // -inf and speed 0).
  template <class T, class PairSpeed, class Visit>
  void scan(const Eigen::ArrayXd& speed, T&& t, PairSpeed&& pair_speed, Visit&& visit) {
    scan(speed, t, pair_speed, visit,
         [&speed](Eigen::Index x, double within) { return within * speed[x]; });
  }
  // The same, a moving body's pairs with fixed ones culled by moved(x, t),
  // how far body x may move within t (at most t speed[x]).
  template <class T, class PairSpeed, class Visit, class Moved>
  void scan(const Eigen::ArrayXd& speed, T&& t, PairSpeed&& pair_speed, Visit&& visit,
            Moved&& moved) {
    for (const auto& [i, j] : fixed_pairs)
      if (!visit(bodies[static_cast<std::size_t>(i)], bodies[static_cast<std::size_t>(j)],
                 -std::numeric_limits<double>::infinity(), 0.0, Eigen::Index{-1}, Eigen::Index{-1}))
        return;
    const auto np = static_cast<Eigen::Index>(partners.size());
    for (std::size_t k = 0; k < members.size(); ++k) {
      double fastest = 0;
      for (const int x : members[k]) fastest = std::max(fastest, speed[x]);
      node_fast[k] = fastest;
    }
    // The partners whose boxes meet the box about every node's reach (at
    // the stretch asked for, which only shrinks): an arm reaching forward
    // leaves the other arm's bodies and much of the scene out of it.
    reachable.clear();
    if (np > 0) {
      const double t0 = t();
      double ulo[3], uhi[3];
      for (int i = 0; i < 3; ++i) {
        ulo[i] = std::numeric_limits<double>::infinity();
        uhi[i] = -ulo[i];
      }
      for (std::size_t k = 0; k < members.size(); ++k) {
        if (members[k].empty()) continue;
        const auto kk = static_cast<Eigen::Index>(k);
        double reach = node_radius[k] + t0 * node_fast[k];
        if (std::isnan(reach))
          reach = std::numeric_limits<double>::infinity();  // an unbounded stretch of a still node
        for (int i = 0; i < 3; ++i) {
          ulo[i] = std::min(ulo[i], nc[i][kk] - reach);
          uhi[i] = std::max(uhi[i], nc[i][kk] + reach);
        }
      }
      for (Eigen::Index p = 0; p < np; ++p)
        if (lo[0][p] <= uhi[0] && hi[0][p] >= ulo[0] && lo[1][p] <= uhi[1] && hi[1][p] >= ulo[1] &&
            lo[2][p] <= uhi[2] && hi[2][p] >= ulo[2])
          reachable.push_back(static_cast<int>(p));
    }
    // Per node: the partners near its sphere, then its bodies against those.
    for (std::size_t k = 0; k < members.size() && !reachable.empty(); ++k) {
      if (members[k].empty()) continue;
      const double fastest = node_fast[k];
      const auto kk = static_cast<Eigen::Index>(k);
      const double cx = nc[0][kk], cy = nc[1][kk], cz = nc[2][kk];
      const double reach = node_radius[k] + t() * fastest;
      // Axis by axis, most partners are out of reach after the first or
      // second (a fused loop: whole-array expressions were a tenth of
      // plan()'s instructions).
      const double r2 = reach * reach;
      near.clear();
      for (const int p : reachable) {
        const double dx = std::max({lo[0][p] - cx, cx - hi[0][p], 0.0});
        double g = dx * dx;
        if (g > r2) continue;
        const double dy = std::max({lo[1][p] - cy, cy - hi[1][p], 0.0});
        g += dy * dy;
        if (g > r2) continue;
        const double dz = std::max({lo[2][p] - cz, cz - hi[2][p], 0.0});
        if (g + dz * dz <= r2) near.push_back(p);
      }
      for (const int x : members[k]) {
        if (near.empty()) break;
        Body& a = placed_body(x);
        const char* checked = &mf[static_cast<std::size_t>(x) * static_cast<std::size_t>(np)];
        const double r = mr[x];
        for (const int p : near) {
          if (!checked[p]) continue;
          const Body& f = bodies[static_cast<std::size_t>(partners[static_cast<std::size_t>(p)])];
          const double d =
              std::sqrt((f.lo - a.centre).cwiseMax(a.centre - f.hi).cwiseMax(0).squaredNorm()) - r;
          if (d > t() * speed[x] || d > moved(Eigen::Index{x}, t())) continue;
          if (!visit(a, bodies[static_cast<std::size_t>(partners[static_cast<std::size_t>(p)])], d,
                     pair_speed(Eigen::Index{x}, Eigen::Index{-1}), Eigen::Index{x},
                     Eigen::Index{-1}))
            return;
        }
      }
    }
    // Pairs of moving bodies, node pair by node pair: the nodes' spheres
    // first (pairs within one node move apart only with a hand's joints).
    for (const NodePair& g : node_pairs) {
      const auto ka = static_cast<std::size_t>(g.a), kb = static_cast<std::size_t>(g.b);
      if (ka != kb) {
        const auto ia = static_cast<Eigen::Index>(ka), ib = static_cast<Eigen::Index>(kb);
        const double dn = std::sqrt((nc[0][ia] - nc[0][ib]) * (nc[0][ia] - nc[0][ib]) +
                                    (nc[1][ia] - nc[1][ib]) * (nc[1][ia] - nc[1][ib]) +
                                    (nc[2][ia] - nc[2][ib]) * (nc[2][ia] - nc[2][ib])) -
                          node_radius[ka] - node_radius[kb];
        if (dn > t() * (node_fast[ka] + node_fast[kb])) continue;
      }
      for (std::size_t i = g.begin; i < g.end; ++i) {
        const auto [x, y] = mm[i];
        const double v = t() * (speed[x] + speed[y]);
        Body& a = placed_body(x);
        Body& b = placed_body(y);
        const double d = (a.centre - b.centre).norm() - mr[x] - mr[y];
        if (d > v) continue;
        if (!visit(a, b, d, pair_speed(Eigen::Index{x}, Eigen::Index{y}), Eigen::Index{x},
                   Eigen::Index{y}))
          return;
      }
    }
  }

  // The least stretch of the motion parameter before a checked pair could
  // touch, at most `enough`; <= 0 in contact. Each pair's sphere bound is
  // taken where it is at least kTrust, FCL's distance nearer. A pair of
  // moving bodies x, y (y -1: x's with a fixed body) closes at most at v;
  // line(x, y) is {w, c}: within a stretch s it also closes by at most
  // w s + c s^2 / 2 (w +inf: no such bound). `moved(x, t)` is line(x, -1)'s
  // bound within t, at most t speed[x], for scan().
  struct Line {
    double w, c;
  };
  template <class PairSpeed, class LineBound, class Moved>
  double advance(const Eigen::ArrayXd& speed, double enough, PairSpeed&& pair_speed,
                 LineBound&& line, Moved&& moved) {
    double t = enough;
    scan(
        speed, [&] { return t; }, pair_speed,
        [&](Body& a, Body& b, double coarse, double v, Eigen::Index x, Eigen::Index y) {
          // The line bound once the speed bound does not settle the pair.
          Line l{std::numeric_limits<double>::infinity(), 0};
          bool lined = x < 0;
          auto bound = [&]() -> const Line& {
            if (!lined) l = line(x, y);
            lined = true;
            return l;
          };
          auto apart = [&](double d) {
            if (d >= t * v) return true;
            const Line& ln = bound();
            return std::isfinite(ln.w) && d >= ln.w * t + ln.c * t * t / 2;
          };
          if (apart(coarse)) return true;
          // d is reached no sooner than d / v, nor than the root of
          // w s + c s^2 / 2 = d.
          auto upto = [&](double d) {
            const Line& ln = bound();
            return std::max(d / v, std::isfinite(ln.w)
                                       ? 2 * d / (ln.w + std::sqrt(ln.w * ln.w + 2 * ln.c * d))
                                       : 0.0);
          };
          Fine f{coarse, false};
          if (!(a.fixed && b.fixed)) f = fine(a, b, coarse);
          if (apart(f.lower)) return true;
          if (f.deep) {
            t = -1;
            return false;
          }
          if (f.lower >= kTrust) {
            t = std::min(t, upto(f.lower));
            return true;
          }
          ++calls;
          const double d = exact_distance(a, b);
          if (d <= 0) {
            t = d;
            return false;
          }
          if (v > 0) t = std::min(t, upto(d));
          return true;
        },
        moved);
    return t;
  }
  template <class PairSpeed>
  double advance(const Eigen::ArrayXd& speed, double enough, PairSpeed&& pair_speed) {
    return advance(
        speed, enough, pair_speed,
        [](Eigen::Index, Eigen::Index) {
          return Line{std::numeric_limits<double>::infinity(), 0};
        },
        [&speed](Eigen::Index x, double within) { return within * speed[x]; });
  }

  // A contact decision for one pair whose bounding volumes are `coarse`
  // apart: spheres apart, or a point certainly inside, settle it; FCL
  // decides the rest.
  bool touching(Body& a, Body& b, double coarse) {
    if (coarse > 0) return false;
    const Fine f = fine(a, b, coarse);
    if (f.lower > 0) return false;
    if (f.deep) return true;
    ++calls;
    return narrow_phase(a, b);
  }

  template <class F>
  void contacts(F&& on_contact) {
    ones.setOnes(static_cast<Eigen::Index>(moving.size()));
    scan(
        ones, [] { return 0.0; }, [](Eigen::Index, Eigen::Index) { return 1.0; },
        [&](Body& a, Body& b, double coarse, double, Eigen::Index, Eigen::Index) {
          return !touching(a, b, coarse) || on_contact(a, b);
        });
  }

  // The colliding pairs among `pairs` where the bodies are posed now (at
  // most `max`), each culled by its bounding volumes first: world boxes for
  // two fixed bodies, bounding spheres otherwise.
  std::vector<Contact> contacts_among(const std::vector<std::pair<int, int>>& pairs,
                                      std::size_t max) {
    std::vector<Contact> out;
    for (const auto& [i, j] : pairs) {
      if (out.size() >= max) break;
      Body& a = bodies[static_cast<std::size_t>(i)];
      Body& b = bodies[static_cast<std::size_t>(j)];
      double coarse = -std::numeric_limits<double>::infinity();
      if (a.fixed && b.fixed) {
        if (boxes_apart(a, b)) continue;
      } else {
        coarse = (with_pose(a).centre - with_pose(b).centre).norm() - a.radius - b.radius;
      }
      if (touching(a, b, coarse)) out.push_back({a.name, b.name});
    }
    return out;
  }
};

struct RobotCollisionModel::Impl {
  const RobotModel* model = nullptr;
  std::vector<Body> links;  // one per link primitive; those no joint moves fixed at their pose
  std::vector<std::pair<int, int>> pairs;  // checked pairs of them (i < j)
  LinkPoses default_poses;  // every link at the model's default state (where unmoved bodies stay)
};

namespace {

// Whether any joint variable moves `link` (the root frame does not move).
bool link_moves(const RobotModel& model, int link) {
  for (int l = link; l > 0;) {
    const Joint& j = model.joints()[static_cast<std::size_t>(
        model.links()[static_cast<std::size_t>(l)].parent_joint)];
    if (j.variable >= 0) return true;
    l = j.parent_link;
  }
  return false;
}

// Marks `b` (a link primitive or a held object, on link b.link) moving when
// a joint variable moves its link, else fixes it where the default state
// puts it: no joint moves it, so every state does.
void place_on_link(const RobotModel& model, const LinkPoses& default_poses, Body& b) {
  if (link_moves(model, b.link))
    b.fixed = false;
  else
    set_fixed(b, default_poses[static_cast<std::size_t>(b.link)] * b.offset);
}

// Whether pair (a, b) is checked on queries: two bodies that never move
// cannot change their contact, and are checked only if they touch (a
// broken model or scene).
bool pair_kept(const RobotModel& model, Body& a, Body& b) {
  if (!pair_checked(model, a, b)) return false;
  if (!(a.fixed && b.fixed)) return true;
  if (boxes_apart(a, b)) return false;
  return narrow_phase(a, b);
}

}  // namespace

RobotCollisionModel::RobotCollisionModel(const RobotModel& model)
    : impl_(std::make_unique<Impl>()) {
  Impl& r = *impl_;
  r.model = &model;
  r.links = make_link_bodies(model);
  r.default_poses = forward_kinematics(model, model.default_state());
  for (Body& b : r.links) place_on_link(model, r.default_poses, b);
  const auto n = static_cast<int>(r.links.size());
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if (pair_kept(model, r.links[static_cast<std::size_t>(i)],
                    r.links[static_cast<std::size_t>(j)]))
        r.pairs.emplace_back(i, j);
}

RobotCollisionModel::~RobotCollisionModel() = default;
RobotCollisionModel::RobotCollisionModel(RobotCollisionModel&&) noexcept = default;
RobotCollisionModel& RobotCollisionModel::operator=(RobotCollisionModel&&) noexcept = default;

const RobotModel& RobotCollisionModel::model() const noexcept { return *impl_->model; }

CollisionChecker::CollisionChecker(const RobotModel& model, const Scene& scene)
    : CollisionChecker(RobotCollisionModel(model), scene) {}

CollisionChecker::CollisionChecker(const RobotCollisionModel& robot, const Scene& scene)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  const RobotModel& model = robot.model();
  // compile() packs moving-body and joint indices into 16 bits each.
  const std::size_t robot_bodies = robot.impl_->links.size() + scene.attached().size();
  if (robot_bodies > kMaxMoving)
    throw PlanningError(ErrorKind::kBadRequest, "scene.attached",
                        std::to_string(scene.attached().size()) + " held objects",
                        "the robot's " + std::to_string(robot.impl_->links.size()) +
                            " link primitives and the held objects may be at most " +
                            std::to_string(kMaxMoving) + " bodies");
  if (static_cast<std::size_t>(model.variable_count()) > kMaxMoving)
    throw PlanningError(
        ErrorKind::kRobotFile, "robot.joints", std::to_string(model.variable_count()),
        "a collision checker handles at most " + std::to_string(kMaxMoving) + " joint variables");
  m.model = &model;
  const auto& links = robot.impl_->links;
  m.bodies.reserve(links.size() + scene.attached().size() + scene.objects().size() + 2);
  for (const Body& b : links) m.bodies.push_back(copy_body(b));
  add_scene_bodies(scene, m.bodies);
  const auto nl = static_cast<int>(links.size()), n = static_cast<int>(m.bodies.size());
  for (int j = nl; j < n; ++j) {
    Body& b = m.bodies[static_cast<std::size_t>(j)];
    if (b.link >= 0) place_on_link(model, robot.impl_->default_poses, b);  // a held object
  }
  // In (i, j) order: the robot's pairs of body i (sorted), then i with
  // each scene body.
  const auto& robot_pairs = robot.impl_->pairs;
  m.all_pairs.reserve(robot_pairs.size() + static_cast<std::size_t>(n * (n - nl)));
  std::size_t next = 0;
  for (int i = 0; i < n; ++i) {
    for (; next < robot_pairs.size() && robot_pairs[next].first == i; ++next)
      m.all_pairs.push_back(robot_pairs[next]);
    for (int j = std::max(i + 1, nl); j < n; ++j)
      if (pair_kept(model, m.bodies[static_cast<std::size_t>(i)],
                    m.bodies[static_cast<std::size_t>(j)]))
        m.all_pairs.emplace_back(i, j);
  }
}

CollisionChecker::~CollisionChecker() = default;
CollisionChecker::CollisionChecker(CollisionChecker&&) noexcept = default;
CollisionChecker& CollisionChecker::operator=(CollisionChecker&&) noexcept = default;

void CollisionChecker::allow_contact(const std::string& object, const std::vector<int>& links) {
  bool found = false;
  for (std::size_t i = 0; i < impl_->bodies.size(); ++i) {
    if (impl_->bodies[i].object != object) continue;
    found = true;
    for (std::size_t j = 0; j < impl_->bodies.size(); ++j)
      if (impl_->bodies[j].kind == BodyKind::kLink &&
          std::find(links.begin(), links.end(), impl_->bodies[j].link) != links.end())
        impl_->allowed.emplace_back(std::min(i, j), std::max(i, j));
  }
  if (!found)
    throw PlanningError(ErrorKind::kUnknownObject, "allow_contact.object", object,
                        "no object of that name in the scene");
  impl_->stale = true;
}

std::vector<Contact> CollisionChecker::restrict_to(const std::vector<int>& variables,
                                                   const Eigen::VectorXd& q, std::size_t max) {
  if (variables.empty()) {
    impl_->stale = true;
    return {};
  }
  std::vector<bool> active(static_cast<std::size_t>(impl_->model->variable_count()), false);
  for (const int v : variables) active.at(static_cast<std::size_t>(v)) = true;
  std::vector<std::pair<int, int>> dropped;
  impl_->compile(active, q, true, &dropped);
  return impl_->contacts_among(dropped, max);
}

bool CollisionChecker::in_collision(const Eigen::VectorXd& q) {
  impl_->ready();
  impl_->pose(q);
  bool hit = false;
  impl_->contacts([&](const Body&, const Body&) {
    hit = true;
    return false;
  });
  return hit;
}

std::vector<Contact> CollisionChecker::contacts(const Eigen::VectorXd& q, std::size_t max) {
  impl_->ready();
  impl_->pose(q);
  std::vector<Contact> out;
  impl_->contacts([&](const Body& a, const Body& b) {
    out.push_back({a.name, b.name});
    return out.size() < max;
  });
  return out;
}

double CollisionChecker::clearance(const Eigen::VectorXd& q, double enough) {
  Impl& m = *impl_;
  m.ready();
  m.pose(q);
  // Every moving body moves one metre per metre; two of them close at up
  // to twice that.
  m.ones.setOnes(static_cast<Eigen::Index>(m.moving.size()));
  return m.advance(m.ones, enough, [](Eigen::Index, Eigen::Index y) { return y < 0 ? 1.0 : 2.0; });
}

double CollisionChecker::time_to_contact(const Eigen::VectorXd& q, const Eigen::VectorXd& rate,
                                         double enough) {
  Impl& m = *impl_;
  m.ready();
  m.pose(q);
  const auto nm = static_cast<Eigen::Index>(m.moving.size());
  m.speed.resize(nm);
  // How far each node's sphere is from the axis of every joint above it
  // (revolute ones; the node's own included), now.
  const std::size_t nn = m.nodes.size();
  for (std::size_t k = 0; k < nn; ++k) {
    if (m.members[k].empty()) continue;
    const auto kk = static_cast<Eigen::Index>(k);
    const Eigen::Vector3d c(m.nc[0][kk], m.nc[1][kk], m.nc[2][kk]);
    for (int j = static_cast<int>(k); j >= 0; j = m.nodes[static_cast<std::size_t>(j)].parent) {
      const auto& t = m.node_poses[static_cast<std::size_t>(j)];
      const Eigen::Vector3d d = c - t.translation(),
                            a = t.linear() * m.nodes[static_cast<std::size_t>(j)].axis;
      m.axis_gap[k * nn + static_cast<std::size_t>(j)] =
          (d - d.dot(a) * a).norm() + m.node_radius[k];
    }
  }
  for (Eigen::Index x = 0; x < nm; ++x) {
    const auto ux = static_cast<std::size_t>(x);
    const auto& lv = m.levers[ux];
    // A joint moves a point at most its distance from the joint's axis
    // per radian. Over the stretch the distance grows by at most how far
    // the joints below move the point, which the chain levers bound by
    // enough * (their speed): so each lever is at most the node sphere's
    // distance from the axis now, plus that.
    double chain = 0;
    for (const auto& [var, lever] : lv) chain += lever * std::abs(rate[var]);
    m.chain_speed[ux] = chain;
    const double slack = enough * chain;
    const std::size_t k = static_cast<std::size_t>(m.moving_node[ux]);
    double v = 0;
    for (std::size_t i = 0; i < lv.size(); ++i) {
      const auto [var, lever] = lv[i];
      const std::size_t j = static_cast<std::size_t>(m.lever_nodes[ux][i]);
      const double arm =
          m.nodes[j].prismatic ? lever : std::min(lever, m.axis_gap[k * nn + j] + slack);
      m.lever_speed[ux][i] = arm * std::abs(rate[var]);
      v += m.lever_speed[ux][i];
    }
    m.speed[x] = v;
  }
  // The line bound (see below) of moving body x in the frame of the
  // joints it shares with moving body y (y -1: none, the root frame):
  // shared joints move both rigidly, and are the first of x's chain.
  auto line_in = [&](Eigen::Index x, Eigen::Index y) -> Impl::Line {
    const auto ux = static_cast<std::size_t>(x);
    const Body& b = m.placed_body(x);
    const auto& lv = m.levers[ux];
    const double slack = enough * m.chain_speed[ux];
    Eigen::Vector3d v = Eigen::Vector3d::Zero(), w = Eigen::Vector3d::Zero();
    double above = 0, below = m.chain_speed[ux], accel = 0, turn = 0;
    for (const std::size_t i : m.lever_order[ux]) {
      const auto [var, lever] = lv[i];
      const int node = m.lever_nodes[ux][i];
      const double r = rate[var], ar = std::abs(r);
      if (y >= 0) {
        const auto& yn = m.lever_nodes[static_cast<std::size_t>(y)];
        if (std::find(yn.begin(), yn.end(), node) != yn.end()) {
          below -= ar * lever;
          continue;
        }
      }
      const Impl::Node& n = m.nodes[static_cast<std::size_t>(node)];
      if (n.prismatic)
        return {std::numeric_limits<double>::infinity(), 0};  // not covered: the chain bound alone
      const auto& t = m.node_poses[static_cast<std::size_t>(node)];
      const Eigen::Vector3d a = t.linear() * n.axis, e = b.centre - t.translation();
      v += r * a.cross(e);
      w += r * a;
      accel += ar * (2 * above * (e.norm() + slack) + below);
      turn += ar * above;
      above += ar;
      below -= ar * lever;
    }
    return {v.norm() + w.norm() * b.radius, accel + turn * b.radius};
  };
  // Against a fixed body, x's own (once a pair needs it); two moving
  // bodies close at most at the sum of theirs, each in the frame of the
  // joints they share.
  auto line = [&](Eigen::Index x, Eigen::Index y) -> Impl::Line {
    if (y >= 0) {
      const Impl::Line a = line_in(x, y), b = line_in(y, x);
      return {a.w + b.w, a.c + b.c};
    }
    const auto ux = static_cast<std::size_t>(x);
    if (m.line_at[ux] != m.epoch) {
      m.line_at[ux] = m.epoch;
      const Impl::Line l = line_in(x, -1);
      m.line_speed[ux] = l.w;
      m.line_accel[ux] = l.c;
    }
    return {m.line_speed[ux], m.line_accel[ux]};
  };
  // Joints that carry both bodies of a pair move them rigidly together,
  // which leaves their distance as it is: only the others count.
  auto pair_speed = [&m](Eigen::Index x, Eigen::Index y) {
    if (y < 0) return m.speed[x];
    const auto& a = m.levers[static_cast<std::size_t>(x)];
    const auto& b = m.levers[static_cast<std::size_t>(y)];
    const auto& sa = m.lever_speed[static_cast<std::size_t>(x)];
    const auto& sb = m.lever_speed[static_cast<std::size_t>(y)];
    double v = 0;
    std::size_t i = 0, j = 0;
    while (i < a.size() || j < b.size()) {
      if (j == b.size() || (i < a.size() && a[i].first < b[j].first)) {
        v += sa[i++];
      } else if (i == a.size() || b[j].first < a[i].first) {
        v += sb[j++];
      } else {
        ++i;
        ++j;
      }
    }
    return v;
  };
  // Along the line q + s rate (either way), a point p of body x moves at
  // |v_c + w x (p - c)| <= |v_c| + |w| radius, with c the body's origin, v_c
  // its velocity (the sum of r_j a_j x (c - o_j) over the joints j moving
  // it, a_j the axis through o_j) and w the sum of r_j a_j: as vectors,
  // which joints turning against each other cancel in, where speed[x] adds
  // their magnitudes. Over the stretch both change: a_j turns at most at
  // the rates of the joints above j (Om_j), |c - o_j| changes only by the
  // joints below j (at most chain * enough, the chain bound), and c moves
  // against o_j at most at Om_j |c - o_j| + (the chain bound of j and the
  // joints below). So |dv_c/ds| <= sum |r_j| (2 Om_j |c - o_j| + below_j)
  // and |dw/ds| <= sum |r_j| Om_j, and within s a point moves at most
  // line_speed s + line_accel s^2 / 2. For a pair of moving bodies the
  // same holds in the frame of the joints they share (their common
  // chain): there each is moved only by its own other joints, the axes of
  // those turned only by the others above them, and the distance between
  // the two is the same in every frame.
  auto moved = [&](Eigen::Index x, double within) {
    const Impl::Line l = line(x, -1);
    return std::min(within * m.speed[x], l.w * within + l.c * within * within / 2);
  };
  return m.advance(m.speed, enough, pair_speed, line, moved);
}

double CollisionChecker::sphere_clearance(const Eigen::VectorXd& q) {
  Impl& m = *impl_;
  m.ready();
  m.pose(q);
  double c = std::numeric_limits<double>::infinity();
  m.ones.setOnes(static_cast<Eigen::Index>(m.moving.size()));
  m.scan(
      m.ones, [] { return std::numeric_limits<double>::infinity(); },
      [](Eigen::Index, Eigen::Index) { return 1.0; },
      [&](Body& a, Body& b, double coarse, double, Eigen::Index, Eigen::Index) {
        c = std::min(c, a.fixed && b.fixed ? coarse : Impl::fine(a, b, coarse).lower);
        return true;
      });
  return c;
}

std::size_t CollisionChecker::narrow_phase_calls() const noexcept { return impl_->calls; }

}  // namespace pbd::planning
