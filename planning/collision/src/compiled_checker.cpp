#include "compiled_checker.hpp"

#include <algorithm>

namespace pbd::planning::collision_detail {

bool CompiledChecker::is_allowed(int i, int j) const {
  return std::find(allowed.begin(), allowed.end(),
                   std::make_pair(std::min(i, j), std::max(i, j))) != allowed.end();
}

void CompiledChecker::compile(const std::vector<bool>& active, const Eigen::VectorXd& q0,
                              bool restricted, std::vector<std::pair<int, int>>* dropped) {
  LinkPoses poses;
  forward_kinematics(*model, q0, poses);
  std::vector<int> anchor(model->links().size(), -1);
  const std::vector<Eigen::Isometry3d> at_q0 = build_chain(active, poses, anchor);
  node_poses = at_q0;
  std::vector<int> index(bodies.size(), -1);  // moving or partner index
  place_bodies(active, poses, anchor, at_q0, index);
  sort_pairs(restricted, index, dropped);
  group_node_pairs();
  bound_nodes();
  const std::size_t nm = moving.size(), np = partners.size();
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

// The nodes: a node per link whose joint's variable is active, parents
// first. anchor[l] becomes the node link l moves rigidly with (-1: none, it
// stays put). Returns the node frames at q0 (`poses`).
std::vector<Eigen::Isometry3d> CompiledChecker::build_chain(const std::vector<bool>& active,
                                                            const LinkPoses& poses,
                                                            std::vector<int>& anchor) {
  const RobotModel& m = *model;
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
    n.rel = (a < 0 ? Eigen::Isometry3d::Identity() : at_q0[static_cast<std::size_t>(a)].inverse()) *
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
  return at_q0;
}

// The robot bodies at q0: those on a node move with it (moving, their
// offsets in the node frame, their levers), the others are fixed where q0
// puts them. index[i] becomes body i's moving index.
void CompiledChecker::place_bodies(const std::vector<bool>& active, const LinkPoses& poses,
                                   const std::vector<int>& anchor,
                                   const std::vector<Eigen::Isometry3d>& at_q0,
                                   std::vector<int>& index) {
  moving.clear();
  moving_node.clear();
  moving_offset.clear();
  levers.clear();
  lever_nodes.clear();
  lever_order.clear();
  lever_speed.clear();
  std::vector<int> var_node(static_cast<std::size_t>(model->variable_count()), -1);
  for (std::size_t k = 0; k < nodes.size(); ++k)
    var_node[static_cast<std::size_t>(nodes[k].variable)] = static_cast<int>(k);
  axis_gap.assign(nodes.size() * nodes.size(), 0.0);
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
    add_levers(b, active, var_node);
  }
}

// The levers of moving body `b` (the last one placed) for the active
// variables, with their nodes (var_node: each variable's node) in chain order.
void CompiledChecker::add_levers(const Body& b, const std::vector<bool>& active,
                                 const std::vector<int>& var_node) {
  std::vector<std::pair<int, double>> lv;
  for (const auto& jl : joint_levers(*model, b.link, b.offset.translation().norm() + b.radius))
    if (active[static_cast<std::size_t>(jl.first)]) lv.push_back(jl);
  std::vector<int> ln;
  ln.reserve(lv.size());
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

// The checked pairs (all but the allowed) into fixed-fixed ones (kept
// unless restricted, else `dropped`), moving-moving ones (mm; dropped too
// when restricted and on one node) and moving-fixed ones (mf, the fixed
// body a partner: index[f] becomes its partner index).
void CompiledChecker::sort_pairs(bool restricted, std::vector<int>& index,
                                 std::vector<std::pair<int, int>>* dropped) {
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
  mf.assign(moving.size() * np, 0);
  for (const auto& [x, y] : mf_pairs)
    mf[static_cast<std::size_t>(x) * np + static_cast<std::size_t>(y)] = 1;
}

// mm sorted by (node a, node b, x, y), packed 16 bits each into one key
// (the constructor keeps both counts within kMaxMoving), and its node pairs.
void CompiledChecker::group_node_pairs() {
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
}

// The bounding volumes as structure of arrays: the partners' world boxes,
// the moving bodies' sphere radii, each node's members and the sphere about
// them (node frame).
void CompiledChecker::bound_nodes() {
  const std::size_t nm = moving.size(), np = partners.size();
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
}

void CompiledChecker::reset() {
  std::vector<bool> all(static_cast<std::size_t>(model->variable_count()), true);
  compile(all, model->default_state(), false);
}

void CompiledChecker::pose(const Eigen::VectorXd& q) {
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

Fine CompiledChecker::fine(Body& a, Body& b, double coarse) {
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

void CompiledChecker::find_reachable(double t0) {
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
  const auto np = static_cast<Eigen::Index>(partners.size());
  for (Eigen::Index p = 0; p < np; ++p)
    if (lo[0][p] <= uhi[0] && hi[0][p] >= ulo[0] && lo[1][p] <= uhi[1] && hi[1][p] >= ulo[1] &&
        lo[2][p] <= uhi[2] && hi[2][p] >= ulo[2])
      reachable.push_back(static_cast<int>(p));
}

bool CompiledChecker::touching(Body& a, Body& b, double coarse) {
  if (coarse > 0) return false;
  const Fine f = fine(a, b, coarse);
  if (f.lower > 0) return false;
  if (f.deep) return true;
  ++calls;
  return narrow_phase(a, b);
}

std::vector<Contact> CompiledChecker::contacts_among(const std::vector<std::pair<int, int>>& pairs,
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

}  // namespace pbd::planning::collision_detail
