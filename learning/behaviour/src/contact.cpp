#include <algorithm>
#include <cmath>
#include <sstream>

#include "pbd/learning/behaviour/contact.hpp"

namespace pbd::learning {

std::string_view to_string(ContactKind k) noexcept {
  switch (k) {
    case ContactKind::kVertexFace:
      return "vertex_face";
    case ContactKind::kFaceVertex:
      return "face_vertex";
    case ContactKind::kEdgeEdge:
      return "edge_edge";
    case ContactKind::kVertexVertex:
      return "vertex_vertex";
    case ContactKind::kVertexEdge:
      return "vertex_edge";
    case ContactKind::kParallelEdges:
      return "parallel_edges";
  }
  return "?";
}

namespace {

void check_pose(const ObjectTrack& o, int step) {
  if (step < 0 || static_cast<std::size_t>(step) >= o.poses.size()) {
    throw BehaviourInputError(o.id, step, "poses", std::to_string(o.poses.size()) + " poses",
                              "no pose for this step");
  }
  const auto& m = o.poses[static_cast<std::size_t>(step)].matrix();
  if (!m.allFinite()) throw BehaviourInputError(o.id, step, "pose", "NaN", "pose is not finite");
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  if (!(r.transpose() * r).isApprox(Eigen::Matrix3d::Identity(), 1e-6)) {
    std::ostringstream s;
    s << r.determinant();
    throw BehaviourInputError(o.id, step, "pose.rotation", "det " + s.str(),
                              "rotation is not orthonormal");
  }
}

// A vertex (table frame) against a convex object posed at `pose`: the
// active faces (within tol of the surface), or throws if it lies deeper than
// tol inside.
bool active_faces(const Polyhedron& shape, const Eigen::Isometry3d& pose, const Eigen::Vector3d& p,
                  double tol, std::vector<int>& active, double& depth) {
  const Eigen::Vector3d q = pose.inverse() * p;
  double maxd = -1e300;
  const int nf = static_cast<int>(shape.faces().size());
  for (int f = 0; f < nf; ++f) maxd = std::max(maxd, shape.normal(f).dot(q) - shape.offset(f));
  depth = -maxd;
  if (maxd > tol) return false;
  active.clear();
  if (maxd < -tol) return true;  // penetrating: caller throws
  for (int f = 0; f < nf; ++f) {
    if (shape.normal(f).dot(q) - shape.offset(f) >= -tol) active.push_back(f);
  }
  return true;
}

int edge_of(const Polyhedron& shape, int f0, int f1) {
  const auto& e = shape.edges();
  for (std::size_t i = 0; i < e.size(); ++i) {
    if ((e[i].faces[0] == f0 && e[i].faces[1] == f1) ||
        (e[i].faces[0] == f1 && e[i].faces[1] == f0)) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

std::string depth_text(double d) {
  std::ostringstream s;
  s << d << " m";
  return s.str();
}

// Vertex contacts of `from` (vertices) against `onto` (faces); `moved_side`
// says whether `from` is the moved object.
void vertex_contacts(const ObjectTrack& from, const ObjectTrack& onto, int env_index,
                     bool moved_side, int step, const ContactOptions& o,
                     std::vector<Contact>& out) {
  const Eigen::Isometry3d& pf = from.poses[static_cast<std::size_t>(step)];
  const Eigen::Isometry3d& po = onto.poses[static_cast<std::size_t>(step)];
  std::vector<int> active;
  const auto& verts = from.shape.vertices();
  for (std::size_t v = 0; v < verts.size(); ++v) {
    const Eigen::Vector3d p = pf * verts[v];
    double depth = 0;
    if (!active_faces(onto.shape, po, p, o.distance_m, active, depth)) continue;
    if (active.empty()) {
      throw BehaviourInputError(from.id, step, "vertices[" + std::to_string(v) + "]",
                                depth_text(depth),
                                "interpenetrates '" + onto.id + "' beyond the contact tolerance");
    }
    if (!moved_side && active.size() >= 3) continue;  // vertex-vertex: found from the moved side
    Contact c;
    c.environment = env_index;
    c.point = p;
    const double sign =
        moved_side ? 1.0 : -1.0;  // normals point from the environment into the moved object
    for (const int f : active) c.normals.push_back(sign * (po.linear() * onto.shape.normal(f)));
    const int vi = static_cast<int>(v);
    if (active.size() == 1) {
      c.kind = moved_side ? ContactKind::kVertexFace : ContactKind::kFaceVertex;
      c.moved_feature = moved_side ? vi : active[0];
      c.environment_feature = moved_side ? active[0] : vi;
    } else if (active.size() == 2) {
      c.kind = ContactKind::kVertexEdge;
      const int e = edge_of(onto.shape, active[0], active[1]);
      c.moved_feature = moved_side ? vi : e;
      c.environment_feature = moved_side ? e : vi;
    } else {
      c.kind = ContactKind::kVertexVertex;
      c.moved_feature = vi;
      c.environment_feature = -1;
      const auto& ev = onto.shape.vertices();
      double best = 1e300;
      for (std::size_t k = 0; k < ev.size(); ++k) {
        const double d = (po * ev[k] - p).norm();
        if (d < best) {
          best = d;
          c.environment_feature = static_cast<int>(k);
        }
      }
    }
    out.push_back(std::move(c));
  }
}

void edge_contacts(const ObjectTrack& a, const ObjectTrack& b, int env_index, int step,
                   const ContactOptions& o, std::vector<Contact>& out) {
  const Eigen::Isometry3d& pa = a.poses[static_cast<std::size_t>(step)];
  const Eigen::Isometry3d& pb = b.poses[static_cast<std::size_t>(step)];
  const Eigen::Vector3d cb = pb * b.shape.centroid();
  const double sin_par = std::sin(o.parallel_rad);
  const double tol = o.distance_m;
  const auto& ea = a.shape.edges();
  const auto& eb = b.shape.edges();
  for (std::size_t i = 0; i < ea.size(); ++i) {
    const Eigen::Vector3d a0 = pa * a.shape.vertices()[static_cast<std::size_t>(ea[i].a)];
    const Eigen::Vector3d a1 = pa * a.shape.vertices()[static_cast<std::size_t>(ea[i].b)];
    const double la = (a1 - a0).norm();
    const Eigen::Vector3d ua = (a1 - a0) / la;
    for (std::size_t j = 0; j < eb.size(); ++j) {
      const Eigen::Vector3d b0 = pb * b.shape.vertices()[static_cast<std::size_t>(eb[j].a)];
      const Eigen::Vector3d b1 = pb * b.shape.vertices()[static_cast<std::size_t>(eb[j].b)];
      const double lb = (b1 - b0).norm();
      const Eigen::Vector3d ub = (b1 - b0) / lb;
      const Eigen::Vector3d cr = ua.cross(ub);
      if (cr.norm() < sin_par) {
        // Parallel: distance of b's line from a's line, then the overlap.
        const Eigen::Vector3d d0 = b0 - a0;
        if ((d0 - d0.dot(ua) * ua).norm() > tol) continue;
        const double s0 = d0.dot(ua);
        const double s1 = (b1 - a0).dot(ua);
        const double lo = std::max(0.0, std::min(s0, s1));
        const double hi = std::min(la, std::max(s0, s1));
        if (hi - lo <= tol) continue;
        for (const double s : {lo, hi}) {
          Contact c;
          c.kind = ContactKind::kParallelEdges;
          c.environment = env_index;
          c.moved_feature = static_cast<int>(i);
          c.environment_feature = static_cast<int>(j);
          c.point = a0 + s * ua;
          for (const int f : eb[j].faces) c.normals.push_back(pb.linear() * b.shape.normal(f));
          out.push_back(std::move(c));
        }
        continue;
      }
      // Closest points of the two lines.
      const Eigen::Vector3d w0 = a0 - b0;
      const double bb = ua.dot(ub);
      const double d = ua.dot(w0);
      const double e = ub.dot(w0);
      const double den = 1 - bb * bb;
      const double s = (bb * e - d) / den;
      const double t = (e - bb * d) / den;
      if (s <= tol || s >= la - tol || t <= tol || t >= lb - tol)
        continue;  // ends are vertex contacts
      const Eigen::Vector3d pa_s = a0 + s * ua;
      const Eigen::Vector3d pb_t = b0 + t * ub;
      if ((pa_s - pb_t).norm() > tol) continue;
      Eigen::Vector3d n = cr.normalized();
      if (n.dot(cb - pb_t) > 0) n = -n;
      Contact c;
      c.kind = ContactKind::kEdgeEdge;
      c.environment = env_index;
      c.moved_feature = static_cast<int>(i);
      c.environment_feature = static_cast<int>(j);
      c.point = 0.5 * (pa_s + pb_t);
      c.normals.push_back(n);
      out.push_back(std::move(c));
    }
  }
}

// Penetration depth of two convex polyhedra by the separating-axis theorem
// (face normals of both and cross products of edge directions): the least
// overlap of their projections, <= 0 when they are apart.
double penetration(const ObjectTrack& a, const ObjectTrack& b, int step) {
  const Eigen::Isometry3d& pa = a.poses[static_cast<std::size_t>(step)];
  const Eigen::Isometry3d& pb = b.poses[static_cast<std::size_t>(step)];
  double depth = 1e300;
  const auto overlap = [&](const Eigen::Vector3d& axis) {
    double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
    for (const auto& v : a.shape.vertices()) {
      const double x = axis.dot(pa * v);
      amin = std::min(amin, x);
      amax = std::max(amax, x);
    }
    for (const auto& v : b.shape.vertices()) {
      const double x = axis.dot(pb * v);
      bmin = std::min(bmin, x);
      bmax = std::max(bmax, x);
    }
    depth = std::min(depth, std::min(amax - bmin, bmax - amin));
  };
  for (std::size_t f = 0; f < a.shape.faces().size(); ++f)
    overlap(pa.linear() * a.shape.normal(static_cast<int>(f)));
  for (std::size_t f = 0; f < b.shape.faces().size(); ++f)
    overlap(pb.linear() * b.shape.normal(static_cast<int>(f)));
  for (const auto& ea : a.shape.edges()) {
    const Eigen::Vector3d ua = pa.linear() * (a.shape.vertices()[static_cast<std::size_t>(ea.b)] -
                                              a.shape.vertices()[static_cast<std::size_t>(ea.a)]);
    for (const auto& eb : b.shape.edges()) {
      const Eigen::Vector3d ub = pb.linear() * (b.shape.vertices()[static_cast<std::size_t>(eb.b)] -
                                                b.shape.vertices()[static_cast<std::size_t>(eb.a)]);
      const Eigen::Vector3d n = ua.cross(ub);
      if (n.norm() > 1e-6 * ua.norm() * ub.norm()) overlap(n.normalized());
    }
  }
  return depth;
}

}  // namespace

std::vector<Contact> find_contacts(const ContactDemonstration& demo, int step,
                                   const ContactOptions& options) {
  check_pose(demo.moved, step);
  std::vector<Contact> out;
  for (std::size_t k = 0; k < demo.environment.size(); ++k) {
    const auto& env = demo.environment[k];
    check_pose(env, step);
    const int ki = static_cast<int>(k);
    // Cheap reject: bounding spheres.
    const double gap =
        (demo.moved.poses[static_cast<std::size_t>(step)] * demo.moved.shape.centroid() -
         env.poses[static_cast<std::size_t>(step)] * env.shape.centroid())
            .norm() -
        demo.moved.shape.radius() - env.shape.radius();
    if (gap > options.distance_m) continue;
    const double depth = penetration(demo.moved, env, step);
    if (depth > options.distance_m) {
      throw BehaviourInputError(demo.moved.id, step, "pose", depth_text(depth),
                                "interpenetrates '" + env.id + "' beyond the contact tolerance");
    }
    vertex_contacts(demo.moved, env, ki, true, step, options, out);
    vertex_contacts(env, demo.moved, ki, false, step, options, out);
    edge_contacts(demo.moved, env, ki, step, options, out);
  }
  // A singular contact's normal opposed by a regular contact of another
  // environment part at the same point belongs to a face glued to that part
  // (a wall standing on the table): drop it. What is left with one normal is
  // a regular contact; repeat until nothing changes.
  const double cos_opposed = -std::cos(options.parallel_rad);
  bool changed = true;
  while (changed) {
    changed = false;
    for (auto& c : out) {
      if (!is_singular(c.kind)) continue;
      for (const auto& r : out) {
        if (is_singular(r.kind) || r.environment == c.environment ||
            (r.point - c.point).norm() > options.distance_m) {
          continue;
        }
        const auto before = c.normals.size();
        std::erase_if(c.normals,
                      [&](const Eigen::Vector3d& g) { return g.dot(r.normals[0]) < cos_opposed; });
        changed = changed || c.normals.size() != before;
      }
      if (c.normals.size() == 1) {
        c.kind = c.kind == ContactKind::kParallelEdges ? ContactKind::kEdgeEdge
                                                       : ContactKind::kVertexFace;
        changed = true;
      }
    }
    std::erase_if(out, [](const Contact& c) { return c.normals.empty(); });
  }
  // A singular contact one of whose normals is the normal of a regular
  // contact at the same point is implied by it (whatever keeps the regular
  // contact keeps the singular one from penetrating): drop it. This is a
  // vertex of a part at a concave corner between two parts.
  const double cos_same = std::cos(options.parallel_rad);
  std::vector<char> implied(out.size(), 0);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const Contact& c = out[i];
    if (!is_singular(c.kind)) continue;
    for (const auto& r : out) {
      if (is_singular(r.kind) || (r.point - c.point).norm() > options.distance_m) continue;
      for (const auto& g : c.normals)
        implied[i] = static_cast<char>(implied[i] || g.dot(r.normals[0]) > cos_same);
    }
  }
  std::vector<Contact> kept;
  kept.reserve(out.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (implied[i] == 0) kept.push_back(std::move(out[i]));
  }
  return kept;
}

}  // namespace pbd::learning
