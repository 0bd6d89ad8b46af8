// The public CollisionChecker and its robot part, RobotCollisionModel: the
// bodies and checked pairs they start from, allowed contacts, restriction,
// and the contact queries. The engine is compiled_checker.hpp; the
// distance queries are in time_to_contact.cpp.

#include "pbd/planning/collision/collision.hpp"

#include <algorithm>
#include <limits>

#include "compiled_checker.hpp"
#include "pbd/planning/error/error.hpp"
#include "pbd/planning/robot/kinematics.hpp"

namespace pbd::planning {

using collision_detail::Body;
using collision_detail::BodyKind;
using collision_detail::kMaxMoving;

std::string to_string(const Contact& c) { return c.first + " and " + c.second; }

struct RobotCollisionModel::Impl {
  const RobotModel* model = nullptr;
  std::vector<Body> links;  // one per link primitive; those no joint moves fixed at their pose
  std::vector<std::pair<int, int>> pairs;  // checked pairs of them (i < j)
  LinkPoses default_poses;  // every link at the model's default state (where unmoved bodies stay)
};

namespace {

// Whether any joint variable moves `link` (the root frame does not move).
bool link_moves(const RobotModel& model, int link) {
  for (int l = link; l > 0;) {
    const Joint& j = model.joints()[static_cast<std::size_t>(
        model.links()[static_cast<std::size_t>(l)].parent_joint)];
    if (j.variable >= 0) return true;
    l = j.parent_link;
  }
  return false;
}

// Marks `b` (a link primitive or a held object, on link b.link) moving when
// a joint variable moves its link, else fixes it where the default state
// puts it: no joint moves it, so every state does.
void place_on_link(const RobotModel& model, const LinkPoses& default_poses, Body& b) {
  if (link_moves(model, b.link))
    b.fixed = false;
  else
    set_fixed(b, default_poses[static_cast<std::size_t>(b.link)] * b.offset);
}

// Whether pair (a, b) is checked on queries: two bodies that never move
// cannot change their contact, and are checked only if they touch (a
// broken model or scene).
bool pair_kept(const RobotModel& model, Body& a, Body& b) {
  if (!pair_checked(model, a, b)) return false;
  if (!(a.fixed && b.fixed)) return true;
  if (boxes_apart(a, b)) return false;
  return narrow_phase(a, b);
}

}  // namespace

RobotCollisionModel::RobotCollisionModel(const RobotModel& model)
    : impl_(std::make_unique<Impl>()) {
  Impl& r = *impl_;
  r.model = &model;
  r.links = collision_detail::make_link_bodies(model);
  r.default_poses = forward_kinematics(model, model.default_state());
  for (Body& b : r.links) place_on_link(model, r.default_poses, b);
  const auto n = static_cast<int>(r.links.size());
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if (pair_kept(model, r.links[static_cast<std::size_t>(i)],
                    r.links[static_cast<std::size_t>(j)]))
        r.pairs.emplace_back(i, j);
}

RobotCollisionModel::~RobotCollisionModel() = default;
RobotCollisionModel::RobotCollisionModel(RobotCollisionModel&&) noexcept = default;
RobotCollisionModel& RobotCollisionModel::operator=(RobotCollisionModel&&) noexcept = default;

const RobotModel& RobotCollisionModel::model() const noexcept { return *impl_->model; }

CollisionChecker::CollisionChecker(const RobotModel& model, const Scene& scene)
    : CollisionChecker(RobotCollisionModel(model), scene) {}

CollisionChecker::CollisionChecker(const RobotCollisionModel& robot, const Scene& scene)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  const RobotModel& model = robot.model();
  // compile() packs moving-body and joint indices into 16 bits each.
  const std::size_t robot_bodies = robot.impl_->links.size() + scene.attached().size();
  if (robot_bodies > kMaxMoving)
    throw PlanningError(ErrorKind::kBadRequest, "scene.attached",
                        std::to_string(scene.attached().size()) + " held objects",
                        "the robot's " + std::to_string(robot.impl_->links.size()) +
                            " link primitives and the held objects may be at most " +
                            std::to_string(kMaxMoving) + " bodies");
  if (static_cast<std::size_t>(model.variable_count()) > kMaxMoving)
    throw PlanningError(
        ErrorKind::kRobotFile, "robot.joints", std::to_string(model.variable_count()),
        "a collision checker handles at most " + std::to_string(kMaxMoving) + " joint variables");
  m.model = &model;
  const auto& links = robot.impl_->links;
  m.bodies.reserve(links.size() + scene.attached().size() + scene.objects().size() + 2);
  for (const Body& b : links) m.bodies.push_back(collision_detail::copy_body(b));
  collision_detail::add_scene_bodies(scene, m.bodies);
  const auto nl = static_cast<int>(links.size()), n = static_cast<int>(m.bodies.size());
  for (int j = nl; j < n; ++j) {
    Body& b = m.bodies[static_cast<std::size_t>(j)];
    if (b.link >= 0) place_on_link(model, robot.impl_->default_poses, b);  // a held object
  }
  // In (i, j) order: the robot's pairs of body i (sorted), then i with
  // each scene body.
  const auto& robot_pairs = robot.impl_->pairs;
  m.all_pairs.reserve(robot_pairs.size() + static_cast<std::size_t>(n * (n - nl)));
  std::size_t next = 0;
  for (int i = 0; i < n; ++i) {
    for (; next < robot_pairs.size() && robot_pairs[next].first == i; ++next)
      m.all_pairs.push_back(robot_pairs[next]);
    for (int j = std::max(i + 1, nl); j < n; ++j)
      if (pair_kept(model, m.bodies[static_cast<std::size_t>(i)],
                    m.bodies[static_cast<std::size_t>(j)]))
        m.all_pairs.emplace_back(i, j);
  }
}

CollisionChecker::~CollisionChecker() = default;
CollisionChecker::CollisionChecker(CollisionChecker&&) noexcept = default;
CollisionChecker& CollisionChecker::operator=(CollisionChecker&&) noexcept = default;

void CollisionChecker::allow_contact(const std::string& object, const std::vector<int>& links) {
  bool found = false;
  for (std::size_t i = 0; i < impl_->bodies.size(); ++i) {
    if (impl_->bodies[i].object != object) continue;
    found = true;
    for (std::size_t j = 0; j < impl_->bodies.size(); ++j)
      if (impl_->bodies[j].kind == BodyKind::kLink &&
          std::find(links.begin(), links.end(), impl_->bodies[j].link) != links.end())
        impl_->allowed.emplace_back(std::min(i, j), std::max(i, j));
  }
  if (!found)
    throw PlanningError(ErrorKind::kUnknownObject, "allow_contact.object", object,
                        "no object of that name in the scene");
  impl_->stale = true;
}

std::vector<Contact> CollisionChecker::restrict_to(const std::vector<int>& variables,
                                                   const Eigen::VectorXd& q, std::size_t max) {
  if (variables.empty()) {
    impl_->stale = true;
    return {};
  }
  std::vector<bool> active(static_cast<std::size_t>(impl_->model->variable_count()), false);
  for (const int v : variables) active.at(static_cast<std::size_t>(v)) = true;
  std::vector<std::pair<int, int>> dropped;
  impl_->compile(active, q, true, &dropped);
  return impl_->contacts_among(dropped, max);
}

bool CollisionChecker::in_collision(const Eigen::VectorXd& q) {
  impl_->ready();
  impl_->pose(q);
  bool hit = false;
  impl_->contacts([&](const Body&, const Body&) {
    hit = true;
    return false;
  });
  return hit;
}

std::vector<Contact> CollisionChecker::contacts(const Eigen::VectorXd& q, std::size_t max) {
  impl_->ready();
  impl_->pose(q);
  std::vector<Contact> out;
  impl_->contacts([&](const Body& a, const Body& b) {
    out.push_back({a.name, b.name});
    return out.size() < max;
  });
  return out;
}

std::size_t CollisionChecker::narrow_phase_calls() const noexcept { return impl_->calls; }

}  // namespace pbd::planning
