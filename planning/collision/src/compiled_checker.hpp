#pragma once

// Private to pbd::planning::collision: the engine behind CollisionChecker.
// compile() turns the robot's links into a reduced chain of the joints
// queries change (Node), sorts the checked pairs into moving-fixed ones
// (culled by the fixed partners' world boxes) and moving-moving ones
// (grouped by their node pair, NodePair), and lays the bounding volumes out
// as structure-of-arrays; a query poses only the chain's nodes, and a
// moving body's own pose only once a pair looks past its bounding sphere.
// scan() walks the pairs a motion could close within a stretch; the contact
// queries, clearance() and time_to_contact() (advance(), Line) are built on
// it. Frames: the robot's root frame; m, rad.

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "bodies.hpp"
#include "pbd/planning/collision/collision.hpp"
#include "pbd/planning/robot/kinematics.hpp"

namespace pbd::planning::collision_detail {

/// Most robot bodies (link primitives and held objects) and joint variables
/// a checker takes: compile() sorts pairs by keys of four 16-bit indices.
constexpr std::size_t kMaxMoving = 0xffff;

/// Distance bounds (spheres, planes) at least this large are taken as they
/// are; smaller ones are measured with FCL, so that the overhang of the
/// cover never makes a near miss look like contact, nor makes certified
/// motions step needlessly short next to an obstacle (m).
constexpr double kTrust = 0.004;

/// The compiled checker: the bodies, the pairs ever checked and allowed,
/// and what compile() makes of them for the variables queries change.
struct CompiledChecker {
  /// One joint of the reduced chain: a variable that queries change. The
  /// links between two such joints, and the bodies on them, move rigidly
  /// with the nearer one, so a query poses only these joints' frames.
  struct Node {
    int parent = -1;  ///< node; -1: `rel` is from the root frame
    /// Parent node frame -> this joint at zero.
    Eigen::Isometry3d rel = Eigen::Isometry3d::Identity();
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
    int variable = -1;
    bool prismatic = false;
    /// A revolute axis along a frame axis (URDF's usual z): 0, 1, 2 with
    /// `sign` +-1, so that a query turns two columns instead of multiplying
    /// by a rotation matrix; -1 for any other axis.
    int frame_axis = -1;
    double sign = 1;
  };

  const RobotModel* model = nullptr;
  std::vector<Body> bodies;
  std::vector<std::pair<int, int>> all_pairs;  ///< every pair ever checked
  std::vector<std::pair<int, int>> allowed;
  std::size_t calls = 0;  ///< narrow-phase (FCL) calls

  // Compiled by compile() for the variables queries change.
  std::vector<Node> nodes;
  std::vector<Eigen::Isometry3d> node_poses;
  std::vector<int> moving;                       // moving bodies
  std::vector<int> moving_node;                  // their nodes
  std::vector<Eigen::Isometry3d> moving_offset;  // their shape frames in the node frames
  std::vector<int> partners;                     // fixed bodies paired with a moving one
  std::vector<char> mf;                          // checked: [moving * partners + partner]
  // Checked pairs of moving bodies (moving indices), by node pair.
  std::vector<std::pair<int, int>> mm;
  /// The node pairs of mm: nodes a <= b, their pairs mm[begin, end).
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
  std::uint64_t epoch = 0;  // 64 bits: a kept checker (planner) may answer queries without end
  // Per moving body, (variable, lever) for every active variable that
  // moves it, by variable: a step dq of the variable moves no point of the
  // body further than lever * |dq|.
  std::vector<std::vector<std::pair<int, double>>> levers;
  // Per moving body, the node of each of its levers' variables, and each
  // lever's share of the body's speed on the current query (scratch).
  std::vector<std::vector<int>> lever_nodes;
  std::vector<std::vector<double>> lever_speed;
  // [node * nodes + ancestor node]: node sphere centre to the ancestor's
  // axis (scratch).
  std::vector<double> axis_gap;
  Eigen::ArrayXd ones, speed;  // per moving body, scratch
  // Per moving body, its levers' indices from the root down the chain (by
  // node: nodes are numbered parents first); for time_to_contact (scratch):
  // how fast the levers move the body (any point, any state), and the
  // line bound's terms (line_at == epoch once they are for this query).
  std::vector<std::vector<std::size_t>> lever_order;
  std::vector<double> chain_speed, line_speed, line_accel;
  std::vector<std::uint64_t> line_at;
  /// Full checking (every variable may change), compiled when a query
  /// comes; `stale` until then.
  bool stale = true;

  [[nodiscard]] bool is_allowed(int i, int j) const;

  /// Sets up queries that change only the variables marked in `active`, the
  /// others staying as in `q0`. With `restricted`, pairs that no active
  /// variable can change are dropped, and so are pairs of two bodies moved
  /// rigidly together: those go to `dropped` (if given), for a check of q0
  /// itself, every body being posed at q0 when this returns.
  void compile(const std::vector<bool>& active, const Eigen::VectorXd& q0, bool restricted,
               std::vector<std::pair<int, int>>* dropped = nullptr);

  /// Compiles for full checking if stale.
  void ready() {
    if (stale) reset();
  }
  void reset();

  /// Poses the chain's nodes (and the node spheres' centres) at `q`.
  void pose(const Eigen::VectorXd& q);

  /// Moving body x with its bounding sphere's centre where the query puts
  /// it; its pose follows when asked for (with_pose()).
  Body& placed_body(Eigen::Index x) {
    Body& b = bodies[static_cast<std::size_t>(moving[static_cast<std::size_t>(x)])];
    if (posed[static_cast<std::size_t>(x)] != epoch) {
      b.centre = *b.node * b.in_node.translation();
      b.pose_stale = true;
      posed[static_cast<std::size_t>(x)] = epoch;
    }
    return b;
  }

  /// What the spheres say about a checked pair; `coarse` is the bounding
  /// volumes' bound (m).
  static Fine fine(Body& a, Body& b, double coarse);

  /// Calls visit(a, b, coarse, speed, x, y) for every checked pair whose
  /// bounding volumes could meet within a stretch t() of the motion
  /// parameter (asked again as it shrinks), until visit returns false.
  /// Moving body x moves at most speed[x] per unit of the parameter, and a
  /// pair closes at most at pair_speed(x, y) (y -1: a fixed body) <=
  /// speed[x] + speed[y]. x, y are the moving bodies of the pair (a and b),
  /// y -1 for a pair with a fixed one, both -1 for two fixed bodies (coarse
  /// -inf and speed 0).
  template <class T, class PairSpeed, class Visit>
  void scan(const Eigen::ArrayXd& speed, T&& t, PairSpeed&& pair_speed, Visit&& visit) {
    scan(speed, t, pair_speed, visit,
         [&speed](Eigen::Index x, double within) { return within * speed[x]; });
  }
  /// The same, a moving body's pairs with fixed ones culled by moved(x, t),
  /// how far body x may move within t (at most t speed[x]).
  template <class T, class PairSpeed, class Visit, class Moved>
  void scan(const Eigen::ArrayXd& speed, T&& t, PairSpeed&& pair_speed, Visit&& visit,
            Moved&& moved) {
    for (const auto& [i, j] : fixed_pairs)
      if (!visit(bodies[static_cast<std::size_t>(i)], bodies[static_cast<std::size_t>(j)],
                 -std::numeric_limits<double>::infinity(), 0.0, Eigen::Index{-1}, Eigen::Index{-1}))
        return;
    for (std::size_t k = 0; k < members.size(); ++k) {
      double fastest = 0;
      for (const int x : members[k]) fastest = std::max(fastest, speed[x]);
      node_fast[k] = fastest;
    }
    reachable.clear();
    if (!partners.empty()) find_reachable(t());
    for (std::size_t k = 0; k < members.size() && !reachable.empty(); ++k)
      if (!members[k].empty() && !scan_node(k, speed, t, pair_speed, visit, moved)) return;
    scan_moving_pairs(speed, t, pair_speed, visit);
  }

  /// Adds to `reachable` the partners whose boxes meet the box about every
  /// node's reach at the stretch t0 (which only shrinks): an arm reaching
  /// forward leaves the other arm's bodies and much of the scene out of it.
  void find_reachable(double t0);

  /// scan()'s pairs of node k's bodies with fixed partners: the partners
  /// near the node's sphere, then its bodies against those. False once
  /// visit() has returned false.
  template <class T, class PairSpeed, class Visit, class Moved>
  bool scan_node(std::size_t k, const Eigen::ArrayXd& speed, T&& t, PairSpeed&& pair_speed,
                 Visit&& visit, Moved&& moved) {
    const auto np = static_cast<Eigen::Index>(partners.size());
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
          return false;
      }
    }
    return true;
  }

  /// scan()'s pairs of moving bodies, node pair by node pair: the nodes'
  /// spheres first (pairs within one node move apart only with a hand's
  /// joints).
  template <class T, class PairSpeed, class Visit>
  void scan_moving_pairs(const Eigen::ArrayXd& speed, T&& t, PairSpeed&& pair_speed,
                         Visit&& visit) {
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

  /// The least stretch of the motion parameter before a checked pair could
  /// touch, at most `enough`; <= 0 in contact. Each pair's sphere bound is
  /// taken where it is at least kTrust, FCL's distance nearer. A pair of
  /// moving bodies x, y (y -1: x's with a fixed body) closes at most at v;
  /// line(x, y) is {w, c}: within a stretch s it also closes by at most
  /// w s + c s^2 / 2 (w +inf: no such bound). `moved(x, t)` is line(x, -1)'s
  /// bound within t, at most t speed[x], for scan().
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

  /// A contact decision for one pair whose bounding volumes are `coarse`
  /// apart: spheres apart, or a point certainly inside, settle it; FCL
  /// decides the rest.
  bool touching(Body& a, Body& b, double coarse);

  /// Calls on_contact(a, b) for every colliding pair where the bodies are
  /// posed now, until it returns false.
  template <class F>
  void contacts(F&& on_contact) {
    ones.setOnes(static_cast<Eigen::Index>(moving.size()));
    scan(
        ones, [] { return 0.0; }, [](Eigen::Index, Eigen::Index) { return 1.0; },
        [&](Body& a, Body& b, double coarse, double, Eigen::Index, Eigen::Index) {
          return !touching(a, b, coarse) || on_contact(a, b);
        });
  }

  /// The colliding pairs among `pairs` where the bodies are posed now (at
  /// most `max`), each culled by its bounding volumes first: world boxes for
  /// two fixed bodies, bounding spheres otherwise.
  std::vector<Contact> contacts_among(const std::vector<std::pair<int, int>>& pairs,
                                      std::size_t max);

  // time_to_contact() (time_to_contact.cpp), for the joint rates `rate`
  // (full state vector) within the stretch `enough`.

  /// Per moving body x: speed[x], the most any of its points moves per
  /// unit of the line parameter (m; each lever at most the node sphere's
  /// distance from the joint's axis plus what the stretch can add), each
  /// lever's share of it (lever_speed) and the chain bound (chain_speed).
  void lever_speeds(const Eigen::VectorXd& rate, double enough);
  /// The line bound (Line; derived at CollisionChecker::time_to_contact())
  /// of moving body x in the frame of the joints it shares with moving body
  /// y (y -1: none, the root frame).
  Line line_in(Eigen::Index x, Eigen::Index y, const Eigen::VectorXd& rate, double enough);
  /// The line bound of a pair: x's own against a fixed body (y -1; kept
  /// for the query), the sum of both in their shared frame otherwise.
  Line line(Eigen::Index x, Eigen::Index y, const Eigen::VectorXd& rate, double enough);
  /// How fast moving bodies x and y (y -1: a fixed body) can close.
  [[nodiscard]] double pair_speed(Eigen::Index x, Eigen::Index y) const;

 private:
  // compile()'s steps, in order.
  std::vector<Eigen::Isometry3d> build_chain(const std::vector<bool>& active,
                                             const LinkPoses& poses, std::vector<int>& anchor);
  void place_bodies(const std::vector<bool>& active, const LinkPoses& poses,
                    const std::vector<int>& anchor, const std::vector<Eigen::Isometry3d>& at_q0,
                    std::vector<int>& index);
  void add_levers(const Body& b, const std::vector<bool>& active, const std::vector<int>& var_node);
  void sort_pairs(bool restricted, std::vector<int>& index,
                  std::vector<std::pair<int, int>>* dropped);
  void group_node_pairs();
  void bound_nodes();
};

}  // namespace pbd::planning::collision_detail

namespace pbd::planning {

/// CollisionChecker's engine (pimpl).
struct CollisionChecker::Impl : collision_detail::CompiledChecker {};

}  // namespace pbd::planning
