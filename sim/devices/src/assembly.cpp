#include "pbd/sim/devices/assembly.hpp"

#include <cmath>
#include <random>
#include <stdexcept>
#include <utility>

namespace pbd::sim {

PolyhedronData box_polyhedron(const Eigen::Vector3d& size, const Eigen::Vector3d& centre) {
  PolyhedronData p;
  const Eigen::Vector3d h = size / 2;
  for (int i = 0; i < 8; ++i) {
    p.vertices.push_back(centre + Eigen::Vector3d((i & 1) ? h.x() : -h.x(),
                                                  (i & 2) ? h.y() : -h.y(),
                                                  (i & 4) ? h.z() : -h.z()));
  }
  p.faces = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  return p;
}

namespace {

// A keyframe of the held object: reach `pose` in `move_s`, then hold it for `hold_s`.
struct Key {
  Eigen::Isometry3d pose;
  double move_s;
  double hold_s;
  // Turn about this line (point, unit axis) instead of straight-line interpolation.
  bool about_line = false;
  Eigen::Vector3d line_point = Eigen::Vector3d::Zero();
};

double min_jerk(double u) { return u * u * u * (10 - 15 * u + 6 * u * u); }

Eigen::Isometry3d interpolate(const Eigen::Isometry3d& a, const Key& k, double u) {
  const double s = min_jerk(u);
  const Eigen::Quaterniond qa(a.linear());
  const Eigen::Quaterniond qb(k.pose.linear());
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = qa.slerp(s, qb).toRotationMatrix();
  if (k.about_line) {
    // A material point on the line stays put: x(s) = l + R(s) R_a^T (x_a - l).
    p.translation() =
        k.line_point + p.linear() * a.linear().transpose() * (a.translation() - k.line_point);
  } else {
    p.translation() = (1 - s) * a.translation() + s * k.pose.translation();
  }
  return p;
}

Eigen::Isometry3d at(const Eigen::Vector3d& t,
                     const Eigen::Matrix3d& r = Eigen::Matrix3d::Identity()) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = r;
  p.translation() = t;
  return p;
}

TrackedObject fixed(std::string id, std::string model, PolyhedronData shape,
                    const Eigen::Isometry3d& pose) {
  TrackedObject o{std::move(id), std::move(model), std::move(shape), {}, {}};
  o.true_poses.push_back(pose);
  return o;
}

api::SubSkill skill(api::SubSkillKind kind, const Eigen::Vector3d& dir, const std::string& moved,
                    const std::string& env, double start, double stop) {
  api::SubSkill s;
  s.kind = kind;
  s.direction = dir;
  s.moved_object = moved;
  s.environment_object = env;
  s.start_s = start;
  s.stop_s = stop;
  return s;
}

TrackedObject table() {
  return fixed("table", "table", box_polyhedron({1.0, 0.8, 0.05}, {0.3, 0.1, -0.025}),
               Eigen::Isometry3d::Identity());
}

}  // namespace

AssemblyRecording record_assembly(AssemblyTask task, const PoseNoise& noise, std::uint64_t seed,
                                  double rate_hz) {
  if (!(rate_hz > 0)) throw std::invalid_argument("record_assembly: rate_hz must be > 0");
  if (!(noise.position_m >= 0) || !(noise.rotation_rad >= 0)) {
    throw std::invalid_argument("record_assembly: noise levels must be >= 0");
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-1.0, 1.0);
  const double speed = 1.0 + 0.3 * jitter(rng);  // demonstrators differ in pace
  AssemblyRecording rec;
  std::vector<Key> keys;
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
  // Scripted time of each key's arrival, to time the truth.
  std::vector<std::pair<int, int>> truth_keys;  // (from key, to key) per truth entry
  const auto move = [&](double s) { return s / speed; };
  switch (task) {
    case AssemblyTask::kPegInHole: {
      const double w = 0.015;           // half width of peg and hole (flush fit)
      const double t = 0.02;            // wall thickness
      const double depth = 0.04;        // hole depth
      const double rim = depth + 0.01;  // rim height above the table
      const Eigen::Vector3d hole(0.3 + 0.05 * jitter(rng), 0.1 + 0.05 * jitter(rng), 0);
      rec.environment.push_back(table());
      const auto part = [&](const std::string& name, const Eigen::Vector3d& lo,
                            const Eigen::Vector3d& hi) {
        rec.environment.push_back(
            fixed("hole." + name, "hole", box_polyhedron(hi - lo, (hi + lo) / 2), at(hole)));
      };
      part("bottom", {-w - t, -w - t, 0}, {w + t, w + t, 0.01});
      part("wall_px", {w, -w - t, 0.01}, {w + t, w + t, rim});
      part("wall_nx", {-w - t, -w - t, 0.01}, {-w, w + t, rim});
      part("wall_py", {-w, w, 0.01}, {w, w + t, rim});
      part("wall_ny", {-w, -w - t, 0.01}, {w, -w, rim});
      rec.moved = {"peg", "peg", box_polyhedron({2 * w, 2 * w, 0.06}, {0, 0, 0.03}), {}, {}};
      start = at(hole + Eigen::Vector3d(0.03 * jitter(rng), 0.03 * jitter(rng), rim + 0.08));
      keys.push_back({at(hole + Eigen::Vector3d(0, 0, rim + 0.03)), move(1.0), 0.1});
      keys.push_back({at(hole + Eigen::Vector3d(0, 0, rim)), move(0.6), 0.4});   // at the entrance
      keys.push_back({at(hole + Eigen::Vector3d(0, 0, 0.01)), move(1.2), 0.5});  // on the bottom
      rec.truth.push_back(skill(api::SubSkillKind::kSlideTranslation, -Eigen::Vector3d::UnitZ(),
                                "peg", "hole", 0, 0));
      truth_keys.emplace_back(-1, 1);
      rec.truth.push_back(skill(api::SubSkillKind::kMakeContactTranslation,
                                -Eigen::Vector3d::UnitZ(), "peg", "hole", 0, 0));
      truth_keys.emplace_back(1, 2);
      break;
    }
    case AssemblyTask::kBoxOnTable: {
      rec.environment.push_back(table());
      const Eigen::Vector3d size(0.08, 0.06, 0.05);
      rec.moved = {"box", "box", box_polyhedron(size), {}, {}};
      const double tilt = (0.2 + 0.05 * jitter(rng)) * (jitter(rng) < 0 ? -1 : 1);  // rad about y
      const Eigen::Matrix3d r(Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()));
      const Eigen::Vector3d xy(0.3 + 0.1 * jitter(rng), 0.1 + 0.1 * jitter(rng), 0);
      // The bottom edge that is lowest: +x for a positive tilt about y.
      const Eigen::Vector3d edge_local(tilt > 0 ? size.x() / 2 : -size.x() / 2, 0, -size.z() / 2);
      const double touch_z = -(r * edge_local).z();
      start = at(xy + Eigen::Vector3d(0.01 * jitter(rng), 0.01 * jitter(rng), touch_z + 0.1), r);
      const Eigen::Isometry3d touch = at(xy + Eigen::Vector3d(0, 0, touch_z), r);
      keys.push_back({touch, move(1.2), 0.4});
      const Eigen::Vector3d edge = touch * edge_local;
      Key down{at(edge - edge_local), move(1.0), 0.5, true, edge};
      keys.push_back(down);
      rec.truth.push_back(skill(api::SubSkillKind::kMakeContactTranslation,
                                -Eigen::Vector3d::UnitZ(), "box", "table", 0, 0));
      truth_keys.emplace_back(-1, 0);
      rec.truth.push_back(skill(api::SubSkillKind::kMakeContactRotation,
                                Eigen::Vector3d::UnitY() * (tilt > 0 ? -1.0 : 1.0), "box", "table",
                                0, 0));
      truth_keys.emplace_back(0, 1);
      break;
    }
    case AssemblyTask::kBlockIntoCorner: {
      rec.environment.push_back(table());
      rec.environment.push_back(fixed("wall_x", "wall_x",
                                      box_polyhedron({0.02, 0.42, 0.1}, {-0.01, 0.19, 0.05}),
                                      Eigen::Isometry3d::Identity()));
      rec.environment.push_back(fixed("wall_y", "wall_y",
                                      box_polyhedron({0.4, 0.02, 0.1}, {0.2, -0.01, 0.05}),
                                      Eigen::Isometry3d::Identity()));
      const Eigen::Vector3d size(0.06, 0.04, 0.03);
      rec.moved = {"block", "block", box_polyhedron(size), {}, {}};
      const Eigen::Vector3d land(0.2 + 0.05 * jitter(rng), 0.2 + 0.05 * jitter(rng), size.z() / 2);
      start = at(land + Eigen::Vector3d(0.01 * jitter(rng), 0.01 * jitter(rng), 0.1));
      keys.push_back({at(land), move(1.0), 0.4});
      keys.push_back({at({size.x() / 2, land.y(), land.z()}), move(1.2), 0.4});
      keys.push_back({at({size.x() / 2, size.y() / 2, land.z()}), move(1.2), 0.5});
      rec.truth.push_back(skill(api::SubSkillKind::kMakeContactTranslation,
                                -Eigen::Vector3d::UnitZ(), "block", "table", 0, 0));
      truth_keys.emplace_back(-1, 0);
      rec.truth.push_back(skill(api::SubSkillKind::kMakeContactTranslation,
                                -Eigen::Vector3d::UnitX(), "block", "wall_x", 0, 0));
      truth_keys.emplace_back(0, 1);
      rec.truth.push_back(skill(api::SubSkillKind::kMakeContactTranslation,
                                -Eigen::Vector3d::UnitY(), "block", "wall_y", 0, 0));
      truth_keys.emplace_back(1, 2);
      break;
    }
  }
  // Sample: a short hold at the start, then each key's move and hold.
  const double dt = 1.0 / rate_hz;
  std::vector<double> arrive;  // time each key's move ends
  std::vector<double> leave;   // time each key's hold ends (motion to the next key starts)
  double t = 0;
  const double start_hold = 0.3;
  auto push = [&](const Eigen::Isometry3d& p) {
    rec.stamps_s.push_back(t);
    rec.moved.true_poses.push_back(p);
    t += dt;
  };
  while (t < start_hold) push(start);
  Eigen::Isometry3d from = start;
  double t0 = t;
  for (const auto& k : keys) {
    leave.push_back(t0);
    const double end_move = t0 + k.move_s;
    while (t < end_move) push(interpolate(from, k, (t - t0) / k.move_s));
    arrive.push_back(end_move);
    const double end_hold = end_move + k.hold_s;
    while (t < end_hold) push(k.pose);
    from = k.pose;
    t0 = end_hold;
  }
  for (std::size_t i = 0; i < rec.truth.size(); ++i) {
    const auto [a, b] = truth_keys[i];
    rec.truth[i].start_s = a < 0 ? start_hold : leave[static_cast<std::size_t>(a) + 1];
    rec.truth[i].stop_s = arrive[static_cast<std::size_t>(b)];
  }
  // Environment is fixed; every object gets tracker noise.
  std::normal_distribution<double> pn(0.0, 1.0);
  const auto noisy = [&](const Eigen::Isometry3d& p) {
    Eigen::Isometry3d q = p;
    const Eigen::Vector3d rv(pn(rng) * noise.rotation_rad, pn(rng) * noise.rotation_rad,
                             pn(rng) * noise.rotation_rad);
    if (rv.norm() > 0)
      q.linear() = Eigen::AngleAxisd(rv.norm(), rv.normalized()).toRotationMatrix() * p.linear();
    q.translation() += Eigen::Vector3d(pn(rng), pn(rng), pn(rng)) * noise.position_m;
    return q;
  };
  const std::size_t n = rec.stamps_s.size();
  for (auto& e : rec.environment) e.true_poses.assign(n, e.true_poses.front());
  for (std::size_t i = 0; i < n; ++i) {
    rec.moved.poses.push_back(noisy(rec.moved.true_poses[i]));
    for (auto& e : rec.environment) e.poses.push_back(noisy(e.true_poses[i]));
  }
  return rec;
}

}  // namespace pbd::sim
