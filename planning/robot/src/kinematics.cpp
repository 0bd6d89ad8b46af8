#include "pbd/planning/robot/kinematics.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <random>

#include "pbd/planning/error/error.hpp"

namespace pbd::planning {

void forward_kinematics(const RobotModel& model, const Eigen::VectorXd& q, LinkPoses& poses) {
  const auto& links = model.links();
  const auto& joints = model.joints();
  poses.resize(links.size());
  poses[0].setIdentity();
  for (std::size_t l = 1; l < links.size(); ++l) {
    const Joint& j = joints[static_cast<std::size_t>(links[l].parent_joint)];
    Eigen::Isometry3d t = poses[static_cast<std::size_t>(j.parent_link)] * j.origin;
    if (j.type == JointType::kRevolute) {
      t.linear() = t.linear() * Eigen::AngleAxisd(q[j.variable], j.axis).toRotationMatrix();
    } else if (j.type == JointType::kPrismatic) {
      t.translation() += t.linear() * (j.axis * q[j.variable]);
    }
    poses[l] = t;
  }
}

std::vector<std::pair<int, double>> joint_levers(const RobotModel& model, int link, double extent) {
  std::vector<std::pair<int, double>> out;
  // One allocation: planning asks for every body of a checker per request.
  std::size_t depth = 0;
  for (int l = link; l > 0; l = model
                                    .joints()[static_cast<std::size_t>(
                                        model.links()[static_cast<std::size_t>(l)].parent_joint)]
                                    .parent_link)
    ++depth;
  out.reserve(depth);
  double below = extent;
  for (int l = link; l > 0;) {
    const Joint& j = model.joints()[static_cast<std::size_t>(
        model.links()[static_cast<std::size_t>(l)].parent_joint)];
    if (j.variable >= 0)
      out.emplace_back(j.variable, j.type == JointType::kPrismatic ? 1.0 : below);
    below += j.origin.translation().norm();
    l = j.parent_link;
  }
  std::sort(out.begin(), out.end());
  return out;
}

LinkPoses forward_kinematics(const RobotModel& model, const Eigen::VectorXd& q) {
  model.check_state(q, "q");
  LinkPoses p;
  forward_kinematics(model, q, p);
  return p;
}

Eigen::Matrix<double, 6, Eigen::Dynamic> jacobian(const RobotModel& model, const LinkPoses& poses,
                                                  const Group& group, int link) {
  Eigen::Matrix<double, 6, Eigen::Dynamic> J = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(
      6, static_cast<Eigen::Index>(group.variables.size()));
  const Eigen::Vector3d p = poses[static_cast<std::size_t>(link)].translation();
  for (int l = link; l > 0;) {
    const Joint& j = model.joints()[static_cast<std::size_t>(
        model.links()[static_cast<std::size_t>(l)].parent_joint)];
    if (j.variable >= 0) {
      const auto it = std::find(group.variables.begin(), group.variables.end(), j.variable);
      if (it != group.variables.end()) {
        const auto c = static_cast<Eigen::Index>(it - group.variables.begin());
        const Eigen::Isometry3d& tj = poses[static_cast<std::size_t>(j.child_link)];
        const Eigen::Vector3d z = tj.linear() * j.axis;
        if (j.type == JointType::kRevolute) {
          J.col(c) << z.cross(p - tj.translation()), z;
        } else {
          J.col(c) << z, Eigen::Vector3d::Zero();
        }
      }
    }
    l = j.parent_link;
  }
  return J;
}

Eigen::Matrix<double, 6, 1> pose_error(const Eigen::Isometry3d& target,
                                       const Eigen::Isometry3d& current) {
  Eigen::Matrix<double, 6, 1> e;
  const Eigen::AngleAxisd aa(target.linear() * current.linear().transpose());
  e << target.translation() - current.translation(), aa.axis() * aa.angle();
  return e;
}

namespace {

// Rotation errors count as metres at this lever arm, so that one damping
// and one step rule fit both parts of the error.
constexpr double kRotationWeight = 0.2;

// Null-space refinement after convergence: iterations and step scale.
constexpr int kNullSpaceIterations = 100;
// Share of the limit-avoidance step taken while still converging (small, so
// that it does not fight the task).
constexpr double kInLoopShare = 0.1;

double limit_cost(const Eigen::VectorXd& g, const Eigen::VectorXd& mid,
                  const Eigen::VectorXd& range) {
  return (g - mid).cwiseQuotient(range).squaredNorm();
}

double weighted_norm(const Eigen::Matrix<double, 6, 1>& e) {
  return std::sqrt(e.head<3>().squaredNorm() +
                   kRotationWeight * kRotationWeight * e.tail<3>().squaredNorm());
}

using Error = Eigen::Matrix<double, 6, 1>;

// One solve_ik() call: the group's limits, the target, the full state whose
// other joints stay as seeded, and the weighted steps towards the target.
struct IkSolver {
  IkSolver(const RobotModel& m, const Group& g, const Eigen::Isometry3d& t,
           const Eigen::VectorXd& seed, const IkOptions& opts)
      : model(m),
        group(g),
        target(t),
        o(opts),
        n(static_cast<Eigen::Index>(g.variables.size())),
        lo(n),
        hi(n),
        full(seed) {
    for (Eigen::Index i = 0; i < n; ++i) {
      lo[i] = model.lower()[group.variables[static_cast<std::size_t>(i)]];
      hi[i] = model.upper()[group.variables[static_cast<std::size_t>(i)]];
    }
    mid = (lo + hi) / 2;
    range = (hi - lo).cwiseMax(1e-9);
    W.diagonal().tail<3>().setConstant(kRotationWeight);
  }

  // The tip's pose error (pose_error()) with the group's joints at g.
  Error set(const Eigen::VectorXd& g) {
    for (Eigen::Index i = 0; i < n; ++i) full[group.variables[static_cast<std::size_t>(i)]] = g[i];
    forward_kinematics(model, full, poses);
    return pose_error(target, poses[static_cast<std::size_t>(group.tip_link)]);
  }
  [[nodiscard]] bool within(const Error& e) const {
    return e.head<3>().norm() <= o.position_tolerance &&
           e.tail<3>().norm() <= o.orientation_tolerance;
  }
  // The weighted Jacobian of the tip at the state set last.
  [[nodiscard]] Eigen::Matrix<double, 6, Eigen::Dynamic> weighted_jacobian() const {
    return W * jacobian(model, poses, group, group.tip_link);
  }

  bool converge(Eigen::VectorXd& g);
  bool correct(Eigen::VectorXd& c);
  void towards_mid_range(Eigen::VectorXd& g);

  const RobotModel& model;
  const Group& group;
  const Eigen::Isometry3d& target;
  const IkOptions& o;
  const Eigen::Index n;
  Eigen::VectorXd lo, hi, mid, range;  // the group's joint limits, their middles and spans
  Eigen::VectorXd full;
  LinkPoses poses;
  Eigen::Matrix<double, 6, 6> W = Eigen::Matrix<double, 6, 6>::Identity();  // error weights
};

// Damped least squares (LM damping) from g until the pose is within
// tolerance, the iterations run out or the damping grows past use (a
// local minimum, often a joint limit). False when the deadline passed.
bool IkSolver::converge(Eigen::VectorXd& g) {
  Error e = set(g);
  double err = weighted_norm(e);
  double lambda = 1e-2;
  for (int it = 0; it < o.max_iterations; ++it) {
    if (within(e)) break;
    if (std::chrono::steady_clock::now() >= o.deadline) return false;
    const Eigen::Matrix<double, 6, Eigen::Dynamic> J = weighted_jacobian();
    const Error ew = W * e;
    // Damped least squares: dq = J^T (J J^T + lambda^2 I)^-1 e.
    const Eigen::Matrix<double, 6, 6> A =
        J * J.transpose() + lambda * lambda * Eigen::Matrix<double, 6, 6>::Identity();
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(A);
    const Eigen::VectorXd dq_task = J.transpose() * ldlt.solve(ew);
    // Redundancy: the gradient of sum ((q - mid) / range)^2, projected into
    // the null space of the task, pulls the joints to their mid ranges.
    Eigen::VectorXd dq = dq_task;
    if (o.limit_avoidance_gain > 0) {
      const Eigen::VectorXd grad = -(g - mid) * (kInLoopShare * o.limit_avoidance_gain);
      dq += grad - J.transpose() * ldlt.solve(J * grad);
    }
    Eigen::VectorXd cand = (g + dq).cwiseMax(lo).cwiseMin(hi);
    Error ec = set(cand);
    double errc = weighted_norm(ec);
    if (errc >= err && o.limit_avoidance_gain > 0) {
      cand = (g + dq_task).cwiseMax(lo).cwiseMin(hi);
      ec = set(cand);
      errc = weighted_norm(ec);
    }
    if (errc < err) {
      g = cand;
      e = ec;
      err = errc;
      lambda = std::max(lambda * 0.5, 1e-5);
    } else {
      lambda *= 4;
      if (lambda > 1e2) break;  // a local minimum (often a joint limit): restart
    }
  }
  return true;
}

// Gauss-Newton steps from c back onto the pose; whether c is then within
// tolerance.
bool IkSolver::correct(Eigen::VectorXd& c) {
  Error ec = set(c);
  for (int k = 0; k < 3; ++k) {
    const Eigen::Matrix<double, 6, Eigen::Dynamic> jac = weighted_jacobian();
    c = (c +
         jac.transpose() * (jac * jac.transpose() + 1e-8 * Eigen::Matrix<double, 6, 6>::Identity())
                               .ldlt()
                               .solve(W * ec))
            .cwiseMax(lo)
            .cwiseMin(hi);
    ec = set(c);
  }
  return within(ec);
}

// Redundancy resolution from a converged g: move along the task's null
// space towards mid range while a damped correction keeps the pose within
// tolerance.
void IkSolver::towards_mid_range(Eigen::VectorXd& g) {
  for (int it = 0; it < kNullSpaceIterations; ++it) {
    set(g);
    const Eigen::Matrix<double, 6, Eigen::Dynamic> J = weighted_jacobian();
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(
        J * J.transpose() + 1e-8 * Eigen::Matrix<double, 6, 6>::Identity());
    bool moved = false;
    // Backtracking: halve the step until the pose can be kept.
    for (double share = o.limit_avoidance_gain; share > o.limit_avoidance_gain / 32 && !moved;
         share /= 2) {
      const Eigen::VectorXd grad = -(g - mid) * share;
      Eigen::VectorXd cand =
          (g + grad - J.transpose() * ldlt.solve(J * grad)).cwiseMax(lo).cwiseMin(hi);
      if (correct(cand) && limit_cost(cand, mid, range) < limit_cost(g, mid, range) - 1e-9) {
        g = cand;
        moved = true;
      }
    }
    if (!moved) break;
  }
}

}  // namespace

api::Result<Eigen::VectorXd, IkFailure> solve_ik(const RobotModel& model, const Group& group,
                                                 const Eigen::Isometry3d& target,
                                                 const Eigen::VectorXd& seed, const IkOptions& o) {
  using R = api::Result<Eigen::VectorXd, IkFailure>;
  model.check_state(seed, "ik.seed");
  if (group.tip_link < 0)
    throw PlanningError(ErrorKind::kBadRequest, "ik.group", group.name,
                        "inverse kinematics needs a group that is one chain");
  if (!target.matrix().allFinite())
    throw PlanningError(ErrorKind::kBadRequest, "ik.target", "non-finite",
                        "the target pose must be finite");
  IkSolver s(model, group, target, seed, o);
  const Eigen::Index n = s.n;
  std::mt19937_64 rng(o.seed);
  IkFailure failure;
  failure.best_position_error = failure.best_orientation_error = INFINITY;
  double best = INFINITY;
  int rejected = 0;
  Eigen::VectorXd g(n);
  for (int attempt = 0; attempt < o.max_attempts; ++attempt) {
    if (attempt == 0) {
      for (Eigen::Index i = 0; i < n; ++i)
        g[i] = seed[group.variables[static_cast<std::size_t>(i)]];
      g = g.cwiseMax(s.lo).cwiseMin(s.hi);
    } else {
      for (Eigen::Index i = 0; i < n; ++i)
        g[i] = std::uniform_real_distribution<double>(s.lo[i], s.hi[i])(rng);
    }
    failure.attempts = attempt + 1;
    if (!s.converge(g)) {
      failure.status = IkStatus::kTimeout;
      failure.message = "inverse kinematics for " + group.name + " ran out of time after " +
                        std::to_string(attempt + 1) + " attempts";
      return R::fail(failure);
    }
    Error e = s.set(g);
    if (s.within(e) && o.limit_avoidance_gain > 0) {
      s.towards_mid_range(g);
      e = s.set(g);
    }
    if (weighted_norm(e) < best) {
      best = weighted_norm(e);
      failure.best_position_error = e.head<3>().norm();
      failure.best_orientation_error = e.tail<3>().norm();
    }
    if (s.within(e)) {
      if (!o.accept || o.accept(s.full)) return R::ok(s.full);
      ++rejected;
    }
  }
  if (rejected > 0) {
    failure.status = IkStatus::kRejected;
    failure.message = "inverse kinematics for " + group.name + " found " +
                      std::to_string(rejected) + " solutions but every one collides";
  } else {
    failure.status = IkStatus::kNoSolution;
    failure.message =
        "no joint angles of " + group.name + " reach the pose (closest miss " +
        std::to_string(static_cast<int>(std::lround(failure.best_position_error * 1000))) + " mm)";
  }
  return R::fail(failure);
}

}  // namespace pbd::planning
