#include "pbd/planning/robot/robot_model.hpp"

#include <console_bridge/console.h>
#include <tinyxml2.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <mutex>
#include <numbers>
#include <sstream>

#include "pbd/planning/error/error.hpp"

namespace pbd::planning {

// Turns urdfdom's model and the SRDF text into a RobotModel.
class RobotModelBuilder {
 public:
  static RobotModel build(const std::string& urdf_xml, const std::string& srdf_xml);

 private:
  static void prescan_urdf(const std::string& xml);
  static urdf::ModelInterfaceSharedPtr parse_urdf(const std::string& xml);
  static void convert(const urdf::ModelInterface& u, RobotModel& m);
  static void add_joint(const urdf::Joint& uj, RobotModel& m);
  static void read_srdf(const std::string& xml, RobotModel& m);
  // read_srdf()'s steps, one per kind of element, in order.
  static void read_groups(const tinyxml2::XMLElement& robot, RobotModel& m);
  static void read_group_states(const tinyxml2::XMLElement& robot, RobotModel& m);
  static void read_end_effectors(const tinyxml2::XMLElement& robot, RobotModel& m);
  static void read_joint_properties(const tinyxml2::XMLElement& robot, RobotModel& m);
  static void read_disabled_collisions(const tinyxml2::XMLElement& robot, RobotModel& m);
  // The link or joint called `name`; `field` names the SRDF's reference in
  // the PlanningError (kMissingLink, kMissingJoint) when there is none.
  static int link_of(const RobotModel& m, const char* name, const std::string& field);
  static int joint_of(const RobotModel& m, const char* name, const std::string& field);
};

namespace {

[[noreturn]] void fail(ErrorKind k, const std::string& field, const std::string& value,
                       const std::string& why) {
  throw PlanningError(k, field, value, why);
}

std::string read_file(const std::filesystem::path& p, const char* field) {
  std::ifstream in(p, std::ios::binary);
  if (!in) fail(ErrorKind::kRobotFile, field, p.string(), "cannot be opened");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Eigen::Isometry3d to_eigen(const urdf::Pose& p) {
  double x = 0, y = 0, z = 0, w = 1;
  p.rotation.getQuaternion(x, y, z, w);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return t;
}

// urdfdom reports why it rejects a file through console_bridge; keep the
// messages for the exception instead of printing them.
class CaptureHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char* /*file*/,
           int /*line*/) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      if (!messages.empty()) messages += "; ";
      messages += text;
    }
  }
  std::string messages;
};

const char* attr(const tinyxml2::XMLElement* e, const char* name) {
  const char* v = e->Attribute(name);
  return v ? v : "";
}

}  // namespace

void RobotModelBuilder::prescan_urdf(const std::string& xml) {
  // urdfdom rejects a joint whose link is missing but only logs why; this
  // scan names the joint and the link in a typed error first.
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS)
    fail(ErrorKind::kRobotFile, "urdf", "",
         std::string("is not well-formed XML: ") + doc.ErrorStr());
  const auto* robot = doc.FirstChildElement("robot");
  if (!robot) fail(ErrorKind::kRobotFile, "urdf", "", "has no <robot> element");
  std::set<std::string> links;
  for (const auto* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link")) {
    if (!links.insert(attr(l, "name")).second)
      fail(ErrorKind::kRobotFile, "urdf.link", attr(l, "name"), "is defined twice");
  }
  for (const auto* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    for (const char* end : {"parent", "child"}) {
      const auto* e = j->FirstChildElement(end);
      const std::string field = std::string("urdf.joint[") + attr(j, "name") + "]." + end;
      if (!e) fail(ErrorKind::kMissingLink, field, "", "the joint names no link");
      if (!links.count(attr(e, "link")))
        fail(ErrorKind::kMissingLink, field, attr(e, "link"), "no <link> of that name in the URDF");
    }
  }
}

urdf::ModelInterfaceSharedPtr RobotModelBuilder::parse_urdf(const std::string& xml) {
  static std::mutex mutex;  // console_bridge's handler is process-wide
  const std::lock_guard lock(mutex);
  CaptureHandler capture;
  console_bridge::useOutputHandler(&capture);
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    capture.messages += e.what();
  }
  console_bridge::restorePreviousOutputHandler();
  if (!model) fail(ErrorKind::kRobotFile, "urdf", "", "rejected by urdfdom: " + capture.messages);
  return model;
}

namespace {

// A collision primitive of link `link` (URDF meshes are refused).
LinkGeometry link_geometry(const urdf::Collision& c, const std::string& link) {
  LinkGeometry g;
  g.origin = to_eigen(c.origin);
  const std::string field = "urdf.link[" + link + "].collision";
  switch (c.geometry->type) {
    case urdf::Geometry::BOX: {
      const auto& b = static_cast<const urdf::Box&>(*c.geometry);
      g.shape = Shape::box(b.dim.x, b.dim.y, b.dim.z);
      break;
    }
    case urdf::Geometry::CYLINDER: {
      const auto& cy = static_cast<const urdf::Cylinder&>(*c.geometry);
      g.shape = Shape::cylinder(cy.radius, cy.length);
      break;
    }
    case urdf::Geometry::SPHERE:
      g.shape = Shape::sphere(static_cast<const urdf::Sphere&>(*c.geometry).radius);
      break;
    default:
      fail(ErrorKind::kRobotFile, field, "mesh",
           "pbd's collision model takes primitives only (box, cylinder, sphere)");
  }
  return g;
}

// The type of URDF joint `uj` (`field` names it).
JointType joint_type(const urdf::Joint& uj, const std::string& field) {
  switch (uj.type) {
    case urdf::Joint::FIXED:
      return JointType::kFixed;
    case urdf::Joint::REVOLUTE:
    case urdf::Joint::CONTINUOUS:
      return JointType::kRevolute;
    case urdf::Joint::PRISMATIC:
      return JointType::kPrismatic;
    default:
      fail(ErrorKind::kRobotFile, field + ".type", "floating/planar",
           "pbd models fixed, revolute, continuous and prismatic joints only");
  }
}

// A movable joint's axis, limits (rad or m; a continuous joint's are -pi,
// pi) and velocity limit from URDF joint `uj`; its acceleration limit is
// twice the velocity limit until the SRDF says otherwise.
void set_motion(const urdf::Joint& uj, const std::string& field, Joint& j) {
  j.axis = Eigen::Vector3d(uj.axis.x, uj.axis.y, uj.axis.z);
  if (!(j.axis.norm() > 0))
    fail(ErrorKind::kRobotFile, field + ".axis", "0 0 0", "must be non-zero");
  j.axis.normalize();
  if (uj.type == urdf::Joint::CONTINUOUS) {
    j.lower = -std::numbers::pi;
    j.upper = std::numbers::pi;
  } else {
    if (!uj.limits)
      fail(ErrorKind::kRobotFile, field + ".limit", "",
           "a revolute or prismatic joint needs <limit>");
    j.lower = uj.limits->lower;
    j.upper = uj.limits->upper;
  }
  if (!(j.lower <= j.upper))
    fail(ErrorKind::kRobotFile, field + ".limit", std::to_string(j.lower),
         "lower limit above upper limit");
  j.max_velocity = uj.limits ? uj.limits->velocity : 0;
  if (!(j.max_velocity > 0))
    fail(ErrorKind::kRobotFile, field + ".limit.velocity", std::to_string(j.max_velocity),
         "must be positive");
  j.max_acceleration = 2 * j.max_velocity;  // until the SRDF says otherwise
}

}  // namespace

void RobotModelBuilder::convert(const urdf::ModelInterface& u, RobotModel& m) {
  m.name_ = u.getName();
  const auto root = u.getRoot();
  if (!root) fail(ErrorKind::kRobotFile, "urdf", "", "has no root link");
  // Breadth-first from the root: parents before children.
  std::vector<urdf::LinkConstSharedPtr> order{root};
  for (std::size_t i = 0; i < order.size(); ++i)
    for (const auto& c : order[i]->child_links) order.push_back(c);
  for (const auto& ul : order) {
    Link l;
    l.name = ul->name;
    for (const auto& c : ul->collision_array)
      if (c && c->geometry) l.collision.push_back(link_geometry(*c, ul->name));
    m.link_by_name_[l.name] = static_cast<int>(m.links_.size());
    m.links_.push_back(std::move(l));
  }
  for (std::size_t i = 1; i < order.size(); ++i) add_joint(*order[i]->parent_joint, m);
}

// The joint above a link, links known; a movable one gets the next variable.
void RobotModelBuilder::add_joint(const urdf::Joint& uj, RobotModel& m) {
  Joint j;
  j.name = uj.name;
  j.parent_link = m.link_by_name_.at(uj.parent_link_name);
  j.child_link = m.link_by_name_.at(uj.child_link_name);
  j.origin = to_eigen(uj.parent_to_joint_origin_transform);
  const std::string field = "urdf.joint[" + j.name + "]";
  j.type = joint_type(uj, field);
  if (j.type != JointType::kFixed) {
    set_motion(uj, field, j);
    j.variable = static_cast<int>(m.variable_joint_.size());
    m.variable_joint_.push_back(static_cast<int>(m.joints_.size()));
  }
  m.links_[static_cast<std::size_t>(j.child_link)].parent_joint =
      static_cast<int>(m.joints_.size());
  m.joint_by_name_[j.name] = static_cast<int>(m.joints_.size());
  m.joints_.push_back(std::move(j));
}

void RobotModelBuilder::read_srdf(const std::string& xml, RobotModel& m) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS)
    fail(ErrorKind::kRobotFile, "srdf", "",
         std::string("is not well-formed XML: ") + doc.ErrorStr());
  const auto* robot = doc.FirstChildElement("robot");
  if (!robot) fail(ErrorKind::kRobotFile, "srdf", "", "has no <robot> element");
  read_groups(*robot, m);
  read_group_states(*robot, m);
  read_end_effectors(*robot, m);
  read_joint_properties(*robot, m);
  read_disabled_collisions(*robot, m);
}

int RobotModelBuilder::link_of(const RobotModel& m, const char* name, const std::string& field) {
  const auto it = m.link_by_name_.find(name);
  if (it == m.link_by_name_.end())
    fail(ErrorKind::kMissingLink, field, name, "no link of that name in the URDF");
  return it->second;
}

int RobotModelBuilder::joint_of(const RobotModel& m, const char* name, const std::string& field) {
  const auto it = m.joint_by_name_.find(name);
  if (it == m.joint_by_name_.end())
    fail(ErrorKind::kMissingJoint, field, name, "no joint of that name in the URDF");
  return it->second;
}

// Groups: chains and joint lists first, subgroups once every group is known.
void RobotModelBuilder::read_groups(const tinyxml2::XMLElement& robot, RobotModel& m) {
  std::map<std::string, std::vector<std::string>> subgroups;
  for (const auto* g = robot.FirstChildElement("group"); g; g = g->NextSiblingElement("group")) {
    Group group;
    group.name = attr(g, "name");
    const std::string field = "srdf.group[" + group.name + "]";
    for (const auto* c = g->FirstChildElement("chain"); c; c = c->NextSiblingElement("chain")) {
      const int base = link_of(m, attr(c, "base_link"), field + ".chain.base_link");
      const int tip = link_of(m, attr(c, "tip_link"), field + ".chain.tip_link");
      std::vector<int> vars;
      int l = tip;
      while (l != base) {
        const int pj = m.links_[static_cast<std::size_t>(l)].parent_joint;
        if (pj < 0)
          fail(ErrorKind::kRobotFile, field + ".chain", attr(c, "base_link"),
               "is not an ancestor of the tip link");
        const Joint& jt = m.joints_[static_cast<std::size_t>(pj)];
        if (jt.variable >= 0) vars.push_back(jt.variable);
        l = jt.parent_link;
      }
      std::reverse(vars.begin(), vars.end());
      group.variables.insert(group.variables.end(), vars.begin(), vars.end());
      group.base_link = base;
      group.tip_link = tip;
    }
    for (const auto* j = g->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
      const Joint& jt =
          m.joints_[static_cast<std::size_t>(joint_of(m, attr(j, "name"), field + ".joint"))];
      if (jt.variable >= 0) group.variables.push_back(jt.variable);
    }
    for (const auto* s = g->FirstChildElement("group"); s; s = s->NextSiblingElement("group"))
      subgroups[group.name].emplace_back(attr(s, "name"));
    if (!m.groups_.emplace(group.name, group).second)
      fail(ErrorKind::kRobotFile, field, group.name, "group defined twice");
  }
  std::function<std::vector<int>(const std::string&, int)> expand = [&](const std::string& name,
                                                                        int depth) {
    if (depth > 16)
      fail(ErrorKind::kRobotFile, "srdf.group[" + name + "]", name, "subgroups form a cycle");
    std::vector<int> vars = m.groups_.at(name).variables;
    for (const auto& s : subgroups[name]) {
      if (!m.groups_.count(s))
        fail(ErrorKind::kMissingGroup, "srdf.group[" + name + "].group", s,
             "no group of that name in the SRDF");
      const auto sub = expand(s, depth + 1);
      vars.insert(vars.end(), sub.begin(), sub.end());
    }
    return vars;
  };
  for (auto& [name, group] : m.groups_) {
    if (!subgroups[name].empty()) {
      group.variables = expand(name, 0);
      group.tip_link = -1;  // several chains
    }
    if (group.variables.empty())
      fail(ErrorKind::kRobotFile, "srdf.group[" + name + "]", name, "has no movable joint");
  }
}

void RobotModelBuilder::read_group_states(const tinyxml2::XMLElement& robot, RobotModel& m) {
  for (const auto* s = robot.FirstChildElement("group_state"); s;
       s = s->NextSiblingElement("group_state")) {
    const std::string field = std::string("srdf.group_state[") + attr(s, "name") + "]";
    if (!m.groups_.count(attr(s, "group")))
      fail(ErrorKind::kMissingGroup, field + ".group", attr(s, "group"), "no group of that name");
    auto& values = m.group_states_[attr(s, "name")];
    for (const auto* j = s->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
      const Joint& jt =
          m.joints_[static_cast<std::size_t>(joint_of(m, attr(j, "name"), field + ".joint"))];
      if (jt.variable < 0) continue;
      const double v = j->DoubleAttribute("value", std::nan(""));
      if (!(v >= jt.lower && v <= jt.upper))
        fail(ErrorKind::kRobotFile, field + ".joint[" + jt.name + "]", attr(j, "value"),
             "missing or outside the joint limits");
      values.emplace_back(jt.variable, v);
    }
  }
}

void RobotModelBuilder::read_end_effectors(const tinyxml2::XMLElement& robot, RobotModel& m) {
  for (const auto* e = robot.FirstChildElement("end_effector"); e;
       e = e->NextSiblingElement("end_effector")) {
    EndEffector ee;
    ee.name = attr(e, "name");
    const std::string field = "srdf.end_effector[" + ee.name + "]";
    ee.parent_link = link_of(m, attr(e, "parent_link"), field + ".parent_link");
    ee.group = attr(e, "group");
    ee.parent_group = attr(e, "parent_group");
    for (const auto& g : {ee.group, ee.parent_group})
      if (!g.empty() && !m.groups_.count(g))
        fail(ErrorKind::kMissingGroup, field, g, "no group of that name");
    m.end_effectors_.push_back(ee);
  }
}

// Only max_acceleration is read; other properties are left alone.
void RobotModelBuilder::read_joint_properties(const tinyxml2::XMLElement& robot, RobotModel& m) {
  for (const auto* p = robot.FirstChildElement("joint_property"); p;
       p = p->NextSiblingElement("joint_property")) {
    if (std::string(attr(p, "property_name")) != "max_acceleration") continue;
    const std::string field = std::string("srdf.joint_property[") + attr(p, "joint_name") + "]";
    Joint& jt = m.joints_[static_cast<std::size_t>(joint_of(m, attr(p, "joint_name"), field))];
    const double a = p->DoubleAttribute("value", std::nan(""));
    if (!(a > 0))
      fail(ErrorKind::kRobotFile, field + ".value", attr(p, "value"),
           "must be a positive acceleration");
    jt.max_acceleration = a;
  }
}

void RobotModelBuilder::read_disabled_collisions(const tinyxml2::XMLElement& robot, RobotModel& m) {
  for (const auto* d = robot.FirstChildElement("disable_collisions"); d;
       d = d->NextSiblingElement("disable_collisions")) {
    const int a = link_of(m, attr(d, "link1"), "srdf.disable_collisions.link1");
    const int b = link_of(m, attr(d, "link2"), "srdf.disable_collisions.link2");
    m.disabled_.emplace(std::min(a, b), std::max(a, b));
  }
}

RobotModel RobotModelBuilder::build(const std::string& urdf_xml, const std::string& srdf_xml) {
  prescan_urdf(urdf_xml);
  const auto u = parse_urdf(urdf_xml);
  RobotModel m;
  convert(*u, m);
  read_srdf(srdf_xml, m);
  const int n = m.variable_count();
  m.lower_.resize(n);
  m.upper_.resize(n);
  m.max_velocity_.resize(n);
  m.max_acceleration_.resize(n);
  for (int v = 0; v < n; ++v) {
    const Joint& j = m.variable_joint(v);
    m.lower_[v] = j.lower;
    m.upper_[v] = j.upper;
    m.max_velocity_[v] = j.max_velocity;
    m.max_acceleration_[v] = j.max_acceleration;
  }
  return m;
}

RobotModel RobotModel::load(const std::filesystem::path& urdf, const std::filesystem::path& srdf) {
  return from_xml(read_file(urdf, "urdf"), read_file(srdf, "srdf"));
}

RobotModel RobotModel::from_xml(const std::string& urdf_xml, const std::string& srdf_xml) {
  return RobotModelBuilder::build(urdf_xml, srdf_xml);
}

std::vector<std::string> RobotModel::variable_names() const {
  std::vector<std::string> names;
  names.reserve(variable_joint_.size());
  for (const int j : variable_joint_) names.push_back(joints_[static_cast<std::size_t>(j)].name);
  return names;
}

int RobotModel::link_index(const std::string& name) const {
  const auto it = link_by_name_.find(name);
  if (it == link_by_name_.end())
    fail(ErrorKind::kMissingLink, "link", name, "no link of that name in robot '" + name_ + "'");
  return it->second;
}

int RobotModel::joint_index(const std::string& name) const {
  const auto it = joint_by_name_.find(name);
  if (it == joint_by_name_.end())
    fail(ErrorKind::kMissingJoint, "joint", name, "no joint of that name in robot '" + name_ + "'");
  return it->second;
}

const Group& RobotModel::group(const std::string& name) const {
  const auto it = groups_.find(name);
  if (it == groups_.end())
    fail(ErrorKind::kMissingGroup, "group", name,
         "no planning group of that name in robot '" + name_ + "'");
  return it->second;
}

Eigen::VectorXd RobotModel::default_state() const {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(variable_count()).cwiseMax(lower_).cwiseMin(upper_);
  if (group_states_.count("home")) q = named_state("home", q);
  return q;
}

Eigen::VectorXd RobotModel::named_state(const std::string& name, Eigen::VectorXd state) const {
  check_state(state, "state");
  const auto it = group_states_.find(name);
  if (it == group_states_.end())
    fail(ErrorKind::kBadRequest, "group_state", name, "no SRDF group state of that name");
  for (const auto& [v, value] : it->second) state[v] = value;
  return state;
}

bool RobotModel::collision_disabled(int a, int b) const noexcept {
  return disabled_.count({std::min(a, b), std::max(a, b)}) > 0;
}

const Group& RobotModel::arm(api::Hand h) const {
  return group(std::string(api::to_string(h)) + "_arm");
}

int RobotModel::tool_link(api::Hand h) const {
  return link_index(std::string(api::to_string(h)) + "_tcp");
}

const Group& RobotModel::hand(api::Hand h) const {
  return group(std::string(api::to_string(h)) + "_hand");
}

std::vector<int> RobotModel::hand_links(api::Hand h) const {
  const int palm = link_index(std::string(api::to_string(h)) + "_palm");
  std::vector<int> out{palm};
  // Links are ordered parents first, so one pass finds every descendant.
  std::vector<bool> below(links_.size(), false);
  below[static_cast<std::size_t>(palm)] = true;
  for (std::size_t l = 0; l < links_.size(); ++l) {
    const int pj = links_[l].parent_joint;
    if (pj >= 0 &&
        below[static_cast<std::size_t>(joints_[static_cast<std::size_t>(pj)].parent_link)] &&
        !below[l]) {
      below[l] = true;
      out.push_back(static_cast<int>(l));
    }
  }
  return out;
}

void RobotModel::check_state(const Eigen::VectorXd& q, const std::string& field) const {
  if (q.size() != variable_count())
    fail(ErrorKind::kBadState, field, std::to_string(q.size()) + " values",
         "robot '" + name_ + "' has " + std::to_string(variable_count()) + " joint variables");
  for (int i = 0; i < q.size(); ++i)
    if (!std::isfinite(q[i]))
      fail(ErrorKind::kBadState, field + "[" + variable_joint(i).name + "]", std::to_string(q[i]),
           "must be finite");
}

}  // namespace pbd::planning
