#pragma once

// Convex polyhedral object models for the behaviour level (Ogawara et al.
// §4): faces, edges and vertices, with the face planes the contact and DOF
// analysis needs. A non-convex environment object (a plate with a hole) is
// given as several convex parts, each its own object.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "pbd/api/error.hpp"

namespace pbd::learning {

/// Bad behaviour-level input (a polyhedron that is not closed or not convex,
/// a NaN pose, objects that interpenetrate beyond the tolerance). The message
/// and field() name the object and, where there is one, the time step.
class BehaviourInputError : public api::InputError {
 public:
  /// @param object id of the offending object.
  /// @param step time step index, or -1 when the error is not tied to one.
  /// @param field what of the object is wrong, e.g. "pose", "faces[3]".
  /// @param value the offending value as text.
  /// @param reason what is wrong.
  BehaviourInputError(std::string object, int step, const std::string& field, std::string value,
                      const std::string& reason);
  /// Id of the offending object.
  [[nodiscard]] const std::string& object() const noexcept { return object_; }
  /// Time step index, -1 if none.
  [[nodiscard]] int step() const noexcept { return step_; }

 private:
  std::string object_;
  int step_;
};

/// One edge of a polyhedron: two vertex indices and the two faces that meet
/// there (faces[0] runs a -> b in its loop, faces[1] runs b -> a).
struct PolyEdge {
  int a = 0;
  int b = 0;
  std::array<int, 2> faces{0, 0};
};

/// A closed convex polyhedron in its own (object) frame, metres.
/// Construct with Polyhedron::make (validates) or make_box.
class Polyhedron {
 public:
  /// Builds and validates a polyhedron.
  /// @param id object id used in error messages.
  /// @param vertices object-frame vertex positions, m.
  /// @param faces vertex index loops, counter-clockwise seen from outside (>= 3 each).
  /// @throws BehaviourInputError (step -1) if an index is out of range, a
  ///   face is degenerate or not planar, the surface is not closed (every edge
  ///   in exactly two faces, once each way) or the solid is not convex.
  static Polyhedron make(const std::string& id, std::vector<Eigen::Vector3d> vertices,
                         std::vector<std::vector<int>> faces);

  /// Axis-aligned box with the given full sizes (m) centred on `centre`
  /// (object frame). @throws BehaviourInputError if a size is not > 0.
  static Polyhedron box(const std::string& id, const Eigen::Vector3d& size,
                        const Eigen::Vector3d& centre = Eigen::Vector3d::Zero());

  /// Vertex positions, object frame, m.
  [[nodiscard]] const std::vector<Eigen::Vector3d>& vertices() const noexcept { return vertices_; }
  /// Face loops (vertex indices, counter-clockwise from outside).
  [[nodiscard]] const std::vector<std::vector<int>>& faces() const noexcept { return faces_; }
  /// Edges, each once, with the two faces that meet there.
  [[nodiscard]] const std::vector<PolyEdge>& edges() const noexcept { return edges_; }
  /// Outward unit normal of face f (object frame).
  [[nodiscard]] const Eigen::Vector3d& normal(int f) const {
    return normals_[static_cast<std::size_t>(f)];
  }
  /// Plane offset of face f: normal(f).dot(x) == offset(f) on the face, m.
  [[nodiscard]] double offset(int f) const { return offsets_[static_cast<std::size_t>(f)]; }
  /// Mean of the vertices (object frame), m.
  [[nodiscard]] const Eigen::Vector3d& centroid() const noexcept { return centroid_; }
  /// Largest vertex distance from the centroid, m.
  [[nodiscard]] double radius() const noexcept { return radius_; }

 private:
  Polyhedron() = default;
  std::vector<Eigen::Vector3d> vertices_;
  std::vector<std::vector<int>> faces_;
  std::vector<PolyEdge> edges_;
  std::vector<Eigen::Vector3d> normals_;
  std::vector<double> offsets_;
  Eigen::Vector3d centroid_ = Eigen::Vector3d::Zero();
  double radius_ = 0;
};

}  // namespace pbd::learning
