#pragma once

// Contacts between a manipulated convex polyhedron and environment
// polyhedra within a distance tolerance, and the DOF analysis of a contact
// state by screw theory (Ogawara et al. §4.1-4.4): each contact point is a
// linear unilateral constraint n . (v + w x p) >= 0 on the object's twist
// (v, w); singular contacts (vertex-vertex, vertex-edge, parallel edges,
// §4.3) have no unique normal and constrain by the best of the normals of
// their cone (a disjunction).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "pbd/learning/behaviour/polyhedron.hpp"

namespace pbd::learning {

/// A polyhedral object (or convex part of one) and its pose at each time step.
struct ObjectTrack {
  std::string id;  ///< object (or part) id, used in errors
  /// ObjectModel::id this part belongs to (a plate with a hole is several
  /// convex parts of one model); sub-skills name it. Empty: same as id.
  std::string model;
  Polyhedron shape;  ///< its model, object frame
  /// Pose of the object frame in the table frame at each time step.
  std::vector<Eigen::Isometry3d> poses;
};

/// Time-stamped 6-DOF trajectories of one manipulated object and its
/// environment objects, all sampled at the same stamps.
struct ContactDemonstration {
  std::vector<double> stamps_s;          ///< strictly increasing, s
  ObjectTrack moved;                     ///< the manipulated object
  std::vector<ObjectTrack> environment;  ///< fixed or moving environment parts
};

/// Topological type of one contact (feature of the moved object first).
enum class ContactKind {
  kVertexFace = 0,    ///< vertex of the moved object on a face of the environment
  kFaceVertex = 1,    ///< environment vertex on a face of the moved object
  kEdgeEdge = 2,      ///< crossing (non-parallel) edges
  kVertexVertex = 3,  ///< singular
  kVertexEdge = 4,    ///< singular (either way round)
  kParallelEdges = 5  ///< singular: parallel edges overlapping
};
/// "vertex_face", "face_vertex", "edge_edge", "vertex_vertex", "vertex_edge", "parallel_edges".
[[nodiscard]] std::string_view to_string(ContactKind k) noexcept;
/// True for the singular kinds of §4.3.
[[nodiscard]] constexpr bool is_singular(ContactKind k) noexcept {
  return static_cast<int>(k) >= 3;
}

/// One point contact, table frame.
struct Contact {
  ContactKind kind = ContactKind::kVertexFace;
  int environment = 0;  ///< index into ContactDemonstration::environment
  /// Feature indices: a vertex, edge or face index of the moved object /
  /// the environment object, by kind (vertex-edge keeps the vertex on
  /// whichever object has it and -1 for the other's vertex).
  int moved_feature = 0;
  int environment_feature = 0;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  ///< contact point, m
  /// Unit normals pointing from the environment into the moved object: one
  /// for a regular contact, the cone generators for a singular one (after
  /// dropping normals opposed by a regular contact at the same point, i.e.
  /// faces glued between two environment parts).
  /// A singular contact reduced to one normal is reported as vertex_face
  /// (or edge_edge for parallel edges).
  std::vector<Eigen::Vector3d> normals;
};

/// Tolerances of the contact search.
struct ContactOptions {
  double distance_m = 2e-3;  ///< features closer than this touch; deeper penetration is an error, m
  double parallel_rad = 0.02;  ///< edges (and opposed normals) within this angle are parallel, rad
};

/// All contacts of the moved object with the environment at one time step.
/// @throws BehaviourInputError naming the object and step if a pose is not
///   finite or a vertex lies deeper than options.distance_m inside another object.
[[nodiscard]] std::vector<Contact> find_contacts(const ContactDemonstration& demo, int step,
                                                 const ContactOptions& options = {});

/// DOF class of one axis (§4.2, §4.3).
enum class DofClass {
  kMaintaining = 0,          ///< can move (one sign or both) keeping every contact
  kDetaching = 1,            ///< can move only by breaking a contact
  kConstraining = 2,         ///< cannot move either way
  kSingularMaintaining = 3,  ///< as above, decided by a singular contact
  kSingularDetaching = 4,
  kSingularConstraining = 5
};
/// "maintaining", "detaching", "constraining", "singular_maintaining", ...
[[nodiscard]] std::string_view to_string(DofClass c) noexcept;
/// The class without its singular qualifier.
[[nodiscard]] constexpr DofClass regular(DofClass c) noexcept {
  return static_cast<int>(c) >= 3 ? static_cast<DofClass>(static_cast<int>(c) - 3) : c;
}

/// DOF analysis of one contact state. Axes are the table frame's x, y, z.
/// An empty contact set gives all maintaining.
struct DofAnalysis {
  std::array<DofClass, 3> translation{};  ///< pure translation along x, y, z
  std::array<DofClass, 3>
      rotation{};  ///< rotation about an axis parallel to x, y, z placed anywhere
  /// For maintaining/detaching axes, the sign (+1/-1) that is possible
  /// (maintains if any sign maintains, else detaches); 0 if both or none.
  std::array<int, 3> translation_sign{};
  std::array<int, 3> rotation_sign{};
  /// Restricted DOF in translation: number of translational axes that are
  /// not (singular) maintaining, 0-3.
  [[nodiscard]] int restricted_translation() const noexcept;
  /// The same for the rotational axes, 0-3.
  [[nodiscard]] int restricted_rotation() const noexcept;
  friend bool operator==(const DofAnalysis&, const DofAnalysis&) = default;
};

/// Tolerances of the DOF analysis.
struct DofOptions {
  /// A contact velocity component below sin(angle_tol_rad) times the speed
  /// counts as zero, and normals closer than this are one normal (absorbs
  /// rotation noise in the normals), rad.
  double angle_tol_rad = 0.03;
  /// Rotation: a contact point may move this far along its normal per
  /// radian and still count as kept (absorbs position noise of the points), m.
  double length_tol_m = 1e-3;
  /// Rotation axes are searched within this distance of the contact centre, m.
  double length_m = 1.0;
};

/// Classifies the 3 translational and 3 rotational axes for a set of contacts.
/// Translation is a pure translation (w = 0). Rotation w = +/-axis with the
/// linear part v free (the axis may pass anywhere): the regular contacts give
/// linear inequalities in v, solved exactly by enumerating the vertices of the
/// feasible polytope (planes of three constraints at a time); singular
/// contacts are ignored for rotation as §4.3 prescribes and only mark the
/// class singular. For translation a singular contact is evaluated exactly by
/// its normal cone: feasible if some generator g has g.v >= 0.
[[nodiscard]] DofAnalysis analyse_dof(const std::vector<Contact>& contacts,
                                      const DofOptions& options = {});

}  // namespace pbd::learning
