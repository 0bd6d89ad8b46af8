#include <algorithm>
#include <cmath>

#include "pbd/learning/behaviour/contact.hpp"

namespace pbd::learning {

std::string_view to_string(DofClass c) noexcept {
  switch (c) {
    case DofClass::kMaintaining:
      return "maintaining";
    case DofClass::kDetaching:
      return "detaching";
    case DofClass::kConstraining:
      return "constraining";
    case DofClass::kSingularMaintaining:
      return "singular_maintaining";
    case DofClass::kSingularDetaching:
      return "singular_detaching";
    case DofClass::kSingularConstraining:
      return "singular_constraining";
  }
  return "?";
}

int DofAnalysis::restricted_translation() const noexcept {
  return static_cast<int>(std::count_if(translation.begin(), translation.end(), [](DofClass c) {
    return regular(c) != DofClass::kMaintaining;
  }));
}

int DofAnalysis::restricted_rotation() const noexcept {
  return static_cast<int>(std::count_if(rotation.begin(), rotation.end(), [](DofClass c) {
    return regular(c) != DofClass::kMaintaining;
  }));
}

namespace {

enum class Motion { kMaintains, kDetaches, kBlocked };

// One row a . v >= b of a small LP in v (3 unknowns).
struct Row {
  Eigen::Vector3d a;
  double b = 0;
};

// Is {v : a_i . v >= b_i} non-empty? Exact for a bounded system: the box
// rows make it bounded, so it is non-empty iff one of its vertices (three
// rows active) satisfies all rows. Rows are few (one or two per distinct
// contact normal plus six), so plain enumeration is fast and has none of
// the degeneracy troubles of a simplex.
bool feasible(const std::vector<Row>& rows, double slack) {
  const std::size_t n = rows.size();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      for (std::size_t k = j + 1; k < n; ++k) {
        Eigen::Matrix3d m;
        m.row(0) = rows[i].a.transpose();
        m.row(1) = rows[j].a.transpose();
        m.row(2) = rows[k].a.transpose();
        if (std::abs(m.determinant()) < 1e-9) continue;
        const Eigen::Vector3d v =
            m.partialPivLu().solve(Eigen::Vector3d(rows[i].b, rows[j].b, rows[k].b));
        bool ok = true;
        for (const auto& r : rows) {
          if (r.a.dot(v) < r.b - slack) {
            ok = false;
            break;
          }
        }
        if (ok) return true;
      }
    }
  }
  return false;
}

Motion combine(const std::vector<double>& a, double tol) {
  bool detaches = false;
  for (const double x : a) {
    if (x < -tol) return Motion::kBlocked;
    if (x > tol) detaches = true;
  }
  return detaches ? Motion::kDetaches : Motion::kMaintains;
}

// Class of an axis from the motions of its two signs, and the possible sign.
DofClass classify(Motion plus, Motion minus, int& sign) {
  sign = 0;
  if (plus == Motion::kMaintains || minus == Motion::kMaintains) {
    if (plus != minus) sign = plus == Motion::kMaintains ? 1 : -1;
    return DofClass::kMaintaining;
  }
  if (plus == Motion::kDetaches || minus == Motion::kDetaches) {
    if (plus != minus) sign = plus == Motion::kDetaches ? 1 : -1;
    return DofClass::kDetaching;
  }
  return DofClass::kConstraining;
}

DofClass singular_of(DofClass c) { return static_cast<DofClass>(static_cast<int>(c) + 3); }

// Motion of a pure translation u against the contacts (regular only or all).
Motion translate(const std::vector<Contact>& contacts, const Eigen::Vector3d& u, bool with_singular,
                 double tol) {
  std::vector<double> a;
  for (const auto& c : contacts) {
    if (is_singular(c.kind) && !with_singular) continue;
    double best = -1e300;
    for (const auto& g : c.normals) best = std::max(best, g.dot(u));
    a.push_back(best);
  }
  return combine(a, tol);
}

// Motion of a rotation w (unit) with free linear part against the regular
// contacts: can some axis placement keep every contact (maintain), or at
// least break none by penetration (detach)?
Motion rotate(const std::vector<Eigen::Vector3d>& normals,
              const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& w,
              const DofOptions& o) {
  if (normals.empty()) return Motion::kMaintains;
  const double tol = o.length_tol_m;
  const double bound = o.length_m;
  // Group contacts by normal (within the angle tolerance) and keep the
  // tightest bounds of each group: n . v >= lo, n . v <= hi.
  struct Group {
    Eigen::Vector3d n;
    double lo;
    double hi;
  };
  std::vector<Group> groups;
  const double cos_same = std::cos(o.angle_tol_rad);
  for (std::size_t i = 0; i < normals.size(); ++i) {
    auto it = std::find_if(groups.begin(), groups.end(),
                           [&](const Group& g) { return g.n.dot(normals[i]) > cos_same; });
    if (it == groups.end()) {
      groups.push_back({normals[i], -1e300, 1e300});
      it = groups.end() - 1;
    }
    const double b = -it->n.dot(w.cross(points[i]));  // n.(v + w x p) >= 0  <=>  n.v >= b
    it->lo = std::max(it->lo, b);
    it->hi = std::min(it->hi, b);
  }
  std::vector<Row> rows;
  for (int k = 0; k < 3; ++k) {
    rows.push_back({Eigen::Vector3d::Unit(k), -bound});
    rows.push_back({-Eigen::Vector3d::Unit(k), -bound});
  }
  const std::size_t base = rows.size();
  for (const auto& g : groups) {
    rows.push_back({g.n, g.lo - tol});
    rows.push_back({-g.n, -g.hi - tol});  // n.v <= hi + tol
  }
  if (feasible(rows, 1e-12)) return Motion::kMaintains;
  rows.resize(base);
  for (const auto& g : groups) rows.push_back({g.n, g.lo - tol});
  return feasible(rows, 1e-12) ? Motion::kDetaches : Motion::kBlocked;
}

}  // namespace

DofAnalysis analyse_dof(const std::vector<Contact>& contacts, const DofOptions& options) {
  DofAnalysis out;
  const double tol = std::sin(options.angle_tol_rad);
  bool any_singular = false;
  std::vector<Eigen::Vector3d> normals;
  std::vector<Eigen::Vector3d> points;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& c : contacts) {
    if (is_singular(c.kind)) {
      any_singular = true;
      continue;
    }
    normals.push_back(c.normals[0]);
    points.push_back(c.point);
    centre += c.point;
  }
  // Points about their centre keep the LP well scaled.
  if (!points.empty()) centre /= static_cast<double>(points.size());
  for (auto& p : points) p -= centre;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d u = Eigen::Vector3d::Unit(k);
    const DofClass all =
        classify(translate(contacts, u, true, tol), translate(contacts, -u, true, tol),
                 out.translation_sign[static_cast<std::size_t>(k)]);
    int ignored = 0;
    const DofClass reg =
        classify(translate(contacts, u, false, tol), translate(contacts, -u, false, tol), ignored);
    out.translation[static_cast<std::size_t>(k)] =
        any_singular && (all != reg || all == DofClass::kMaintaining) ? singular_of(all) : all;
    const DofClass rot =
        classify(rotate(normals, points, u, options), rotate(normals, points, -u, options),
                 out.rotation_sign[static_cast<std::size_t>(k)]);
    out.rotation[static_cast<std::size_t>(k)] = any_singular ? singular_of(rot) : rot;
  }
  return out;
}

}  // namespace pbd::learning
