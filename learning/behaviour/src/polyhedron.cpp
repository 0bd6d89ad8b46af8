#include "pbd/learning/behaviour/polyhedron.hpp"

#include <cmath>
#include <map>
#include <sstream>
#include <utility>

namespace pbd::learning {
namespace {

std::string field_of(const std::string& object, int step, const std::string& field) {
  std::string f = object;
  if (step >= 0) f += ".steps[" + std::to_string(step) + "]";
  return f + "." + field;
}

}  // namespace

BehaviourInputError::BehaviourInputError(std::string object, int step, const std::string& field,
                                         std::string value, const std::string& reason)
    : api::InputError(field_of(object, step, field), std::move(value),
                      reason + " (object '" + object + "'" +
                          (step >= 0 ? ", time step " + std::to_string(step) : "") + ")"),
      object_(std::move(object)),
      step_(step) {}

Polyhedron Polyhedron::make(const std::string& id, std::vector<Eigen::Vector3d> vertices,
                            std::vector<std::vector<int>> faces) {
  const auto err = [&id](const std::string& field, const std::string& value,
                         const std::string& reason) {
    return BehaviourInputError(id, -1, field, value, reason);
  };
  if (vertices.size() < 4)
    throw err("vertices", std::to_string(vertices.size()), "a polyhedron needs >= 4 vertices");
  if (faces.size() < 4)
    throw err("faces", std::to_string(faces.size()), "a polyhedron needs >= 4 faces");
  Polyhedron p;
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    if (!vertices[i].allFinite())
      throw err("vertices[" + std::to_string(i) + "]", "NaN", "not finite");
    p.centroid_ += vertices[i];
  }
  p.centroid_ /= static_cast<double>(vertices.size());
  for (const auto& v : vertices) p.radius_ = std::max(p.radius_, (v - p.centroid_).norm());
  const double scale_tol = 1e-9 * std::max(1.0, p.radius_);
  // Directed edge -> (face); every undirected edge must appear once each way.
  std::map<std::pair<int, int>, int> directed;
  const int n = static_cast<int>(vertices.size());
  for (std::size_t f = 0; f < faces.size(); ++f) {
    const auto& loop = faces[f];
    const std::string name = "faces[" + std::to_string(f) + "]";
    if (loop.size() < 3)
      throw err(name, std::to_string(loop.size()) + " vertices", "a face needs >= 3 vertices");
    Eigen::Vector3d nsum = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < loop.size(); ++k) {
      const int a = loop[k];
      const int b = loop[(k + 1) % loop.size()];
      if (a < 0 || a >= n) throw err(name, std::to_string(a), "vertex index out of range");
      if (!directed.emplace(std::make_pair(a, b), static_cast<int>(f)).second) {
        throw err(name, std::to_string(a) + "->" + std::to_string(b),
                  "edge used twice in the same direction (faces not consistently oriented)");
      }
      // Newell's normal: robust for any planar polygon.
      const auto& va = vertices[static_cast<std::size_t>(a)];
      const auto& vb = vertices[static_cast<std::size_t>(b)];
      nsum += (va - p.centroid_).cross(vb - p.centroid_);
    }
    if (nsum.norm() < scale_tol) throw err(name, "zero area", "degenerate face");
    const Eigen::Vector3d nrm = nsum.normalized();
    const double off = nrm.dot(vertices[static_cast<std::size_t>(loop[0])]);
    for (const int v : loop) {
      if (std::abs(nrm.dot(vertices[static_cast<std::size_t>(v)]) - off) >
          1e-6 * std::max(1.0, p.radius_)) {
        throw err(name, "vertex " + std::to_string(v), "face is not planar");
      }
    }
    p.normals_.push_back(nrm);
    p.offsets_.push_back(off);
  }
  for (const auto& [ab, f] : directed) {
    const auto back = directed.find({ab.second, ab.first});
    if (back == directed.end()) {
      throw err("faces[" + std::to_string(f) + "]",
                std::to_string(ab.first) + "->" + std::to_string(ab.second),
                "surface not closed: edge has no neighbouring face");
    }
    if (ab.first < ab.second) p.edges_.push_back({ab.first, ab.second, {f, back->second}});
  }
  for (std::size_t f = 0; f < faces.size(); ++f) {
    for (std::size_t v = 0; v < vertices.size(); ++v) {
      if (p.normals_[f].dot(vertices[v]) - p.offsets_[f] > 1e-6 * std::max(1.0, p.radius_)) {
        throw err("faces[" + std::to_string(f) + "]", "vertex " + std::to_string(v) + " outside",
                  "polyhedron is not convex (split it into convex parts)");
      }
    }
  }
  // Euler's formula catches duplicated or unused vertices of a closed surface.
  const long euler = static_cast<long>(vertices.size()) - static_cast<long>(p.edges_.size()) +
                     static_cast<long>(faces.size());
  if (euler != 2)
    throw err("faces", "V-E+F=" + std::to_string(euler), "not a closed genus-0 surface");
  p.vertices_ = std::move(vertices);
  p.faces_ = std::move(faces);
  return p;
}

Polyhedron Polyhedron::box(const std::string& id, const Eigen::Vector3d& size,
                           const Eigen::Vector3d& centre) {
  for (int i = 0; i < 3; ++i) {
    if (!(size[i] > 0)) {
      std::ostringstream s;
      s << size[i];
      throw BehaviourInputError(id, -1, "size[" + std::to_string(i) + "]", s.str(),
                                "box sizes must be > 0");
    }
  }
  const Eigen::Vector3d h = size / 2;
  std::vector<Eigen::Vector3d> v;
  v.reserve(8);
  for (int i = 0; i < 8; ++i) {
    v.push_back(centre + Eigen::Vector3d((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                                         (i & 4) ? h.z() : -h.z()));
  }
  // -x, +x, -y, +y, -z, +z; counter-clockwise from outside.
  std::vector<std::vector<int>> f = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                     {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  return make(id, std::move(v), std::move(f));
}

}  // namespace pbd::learning
