// CollisionChecker's distance queries: clearance() (every moving body at
// one metre per metre), time_to_contact() (the joints' own lever arms and
// the line bound along the given joint rates) and sphere_clearance() (the
// sphere model alone), all on the compiled checker's scan.

#include <algorithm>
#include <cmath>
#include <limits>

#include "compiled_checker.hpp"

namespace pbd::planning {
namespace collision_detail {

void CompiledChecker::lever_speeds(const Eigen::VectorXd& rate, double enough) {
  const auto nm = static_cast<Eigen::Index>(moving.size());
  speed.resize(nm);
  // How far each node's sphere is from the axis of every joint above it
  // (revolute ones; the node's own included), now.
  const std::size_t nn = nodes.size();
  for (std::size_t k = 0; k < nn; ++k) {
    if (members[k].empty()) continue;
    const auto kk = static_cast<Eigen::Index>(k);
    const Eigen::Vector3d c(nc[0][kk], nc[1][kk], nc[2][kk]);
    for (int j = static_cast<int>(k); j >= 0; j = nodes[static_cast<std::size_t>(j)].parent) {
      const auto& t = node_poses[static_cast<std::size_t>(j)];
      const Eigen::Vector3d d = c - t.translation(),
                            a = t.linear() * nodes[static_cast<std::size_t>(j)].axis;
      axis_gap[k * nn + static_cast<std::size_t>(j)] = (d - d.dot(a) * a).norm() + node_radius[k];
    }
  }
  for (Eigen::Index x = 0; x < nm; ++x) {
    const auto ux = static_cast<std::size_t>(x);
    const auto& lv = levers[ux];
    // A joint moves a point at most its distance from the joint's axis
    // per radian. Over the stretch the distance grows by at most how far
    // the joints below move the point, which the chain levers bound by
    // enough * (their speed): so each lever is at most the node sphere's
    // distance from the axis now, plus that.
    double chain = 0;
    for (const auto& [var, lever] : lv) chain += lever * std::abs(rate[var]);
    chain_speed[ux] = chain;
    const double slack = enough * chain;
    const std::size_t k = static_cast<std::size_t>(moving_node[ux]);
    double v = 0;
    for (std::size_t i = 0; i < lv.size(); ++i) {
      const auto [var, lever] = lv[i];
      const std::size_t j = static_cast<std::size_t>(lever_nodes[ux][i]);
      const double arm = nodes[j].prismatic ? lever : std::min(lever, axis_gap[k * nn + j] + slack);
      lever_speed[ux][i] = arm * std::abs(rate[var]);
      v += lever_speed[ux][i];
    }
    speed[x] = v;
  }
}

// Shared joints move both bodies rigidly, and are the first of x's chain.
CompiledChecker::Line CompiledChecker::line_in(Eigen::Index x, Eigen::Index y,
                                               const Eigen::VectorXd& rate, double enough) {
  const auto ux = static_cast<std::size_t>(x);
  const Body& b = placed_body(x);
  const auto& lv = levers[ux];
  const double slack = enough * chain_speed[ux];
  Eigen::Vector3d v = Eigen::Vector3d::Zero(), w = Eigen::Vector3d::Zero();
  double above = 0, below = chain_speed[ux], accel = 0, turn = 0;
  for (const std::size_t i : lever_order[ux]) {
    const auto [var, lever] = lv[i];
    const int node = lever_nodes[ux][i];
    const double r = rate[var], ar = std::abs(r);
    if (y >= 0) {
      const auto& yn = lever_nodes[static_cast<std::size_t>(y)];
      if (std::find(yn.begin(), yn.end(), node) != yn.end()) {
        below -= ar * lever;
        continue;
      }
    }
    const Node& n = nodes[static_cast<std::size_t>(node)];
    if (n.prismatic)
      return {std::numeric_limits<double>::infinity(), 0};  // not covered: the chain bound alone
    const auto& t = node_poses[static_cast<std::size_t>(node)];
    const Eigen::Vector3d a = t.linear() * n.axis, e = b.centre - t.translation();
    v += r * a.cross(e);
    w += r * a;
    accel += ar * (2 * above * (e.norm() + slack) + below);
    turn += ar * above;
    above += ar;
    below -= ar * lever;
  }
  return {v.norm() + w.norm() * b.radius, accel + turn * b.radius};
}

// Against a fixed body, x's own (once a pair needs it); two moving bodies
// close at most at the sum of theirs, each in the frame of the joints they
// share.
CompiledChecker::Line CompiledChecker::line(Eigen::Index x, Eigen::Index y,
                                            const Eigen::VectorXd& rate, double enough) {
  if (y >= 0) {
    const Line a = line_in(x, y, rate, enough), b = line_in(y, x, rate, enough);
    return {a.w + b.w, a.c + b.c};
  }
  const auto ux = static_cast<std::size_t>(x);
  if (line_at[ux] != epoch) {
    line_at[ux] = epoch;
    const Line l = line_in(x, -1, rate, enough);
    line_speed[ux] = l.w;
    line_accel[ux] = l.c;
  }
  return {line_speed[ux], line_accel[ux]};
}

// Joints that carry both bodies of a pair move them rigidly together,
// which leaves their distance as it is: only the others count.
double CompiledChecker::pair_speed(Eigen::Index x, Eigen::Index y) const {
  if (y < 0) return speed[x];
  const auto& a = levers[static_cast<std::size_t>(x)];
  const auto& b = levers[static_cast<std::size_t>(y)];
  const auto& sa = lever_speed[static_cast<std::size_t>(x)];
  const auto& sb = lever_speed[static_cast<std::size_t>(y)];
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
}

}  // namespace collision_detail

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
  m.lever_speeds(rate, enough);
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
  auto line = [&](Eigen::Index x, Eigen::Index y) { return m.line(x, y, rate, enough); };
  auto moved = [&](Eigen::Index x, double within) {
    const Impl::Line l = line(x, -1);
    return std::min(within * m.speed[x], l.w * within + l.c * within * within / 2);
  };
  auto pair_speed = [&m](Eigen::Index x, Eigen::Index y) { return m.pair_speed(x, y); };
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
      [&](collision_detail::Body& a, collision_detail::Body& b, double coarse, double, Eigen::Index,
          Eigen::Index) {
        c = std::min(c, a.fixed && b.fixed ? coarse : Impl::fine(a, b, coarse).lower);
        return true;
      });
  return c;
}

}  // namespace pbd::planning
