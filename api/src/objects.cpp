#include "pbd/api/objects.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "pbd/api/error.hpp"

#ifndef PBD_DATA_DIR
#define PBD_DATA_DIR "data"
#endif

namespace pbd::api {

std::string_view to_string(Shape s) noexcept {
  switch (s) {
    case Shape::kBox:
      return "box";
    case Shape::kCylinder:
      return "cylinder";
    case Shape::kSphere:
      return "sphere";
  }
  return "?";
}

Eigen::AlignedBox3d ObjectTemplate::bounds() const {
  Eigen::AlignedBox3d box;
  for (const auto& p : parts) {
    const Eigen::Vector3d h = p.size / 2;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner((c & 1) ? h.x() : -h.x(), (c & 2) ? h.y() : -h.y(),
                                   (c & 4) ? h.z() : -h.z());
      box.extend(p.pose * corner);
    }
  }
  return box;
}

double ObjectTemplate::footprint_radius() const {
  double r = 0;
  for (const auto& p : parts) {
    const Eigen::Vector3d h = p.size / 2;
    const bool upright = std::abs(std::abs(p.pose.linear()(2, 2)) - 1) < 1e-9;
    if (p.shape == Shape::kSphere || (p.shape == Shape::kCylinder && upright)) {
      r = std::max(r, p.pose.translation().head<2>().norm() + h.x());
      continue;
    }
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner((c & 1) ? h.x() : -h.x(), (c & 2) ? h.y() : -h.y(),
                                   (c & 4) ? h.z() : -h.z());
      r = std::max(r, (p.pose * corner).head<2>().norm());
    }
  }
  return r;
}

bool ObjectTemplate::contains(const Eigen::Vector3d& p) const {
  for (const auto& part : parts) {
    const Eigen::Vector3d q = part.pose.inverse() * p;
    const Eigen::Vector3d h = part.size / 2;
    switch (part.shape) {
      case Shape::kBox:
        if (std::abs(q.x()) <= h.x() && std::abs(q.y()) <= h.y() && std::abs(q.z()) <= h.z())
          return true;
        break;
      case Shape::kCylinder:
        if (q.head<2>().squaredNorm() <= h.x() * h.x() && std::abs(q.z()) <= h.z()) return true;
        break;
      case Shape::kSphere:
        if (q.squaredNorm() <= h.x() * h.x()) return true;
        break;
    }
  }
  return false;
}

const ObjectTemplate* ObjectCatalog::find(std::string_view name) const noexcept {
  for (const auto& o : objects) {
    if (o.name == name) return &o;
  }
  return nullptr;
}

std::size_t ObjectCatalog::index_of(std::string_view name) const {
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].name == name) return i;
  }
  throw InputError("object", std::string(name), "no such object in the catalogue");
}

namespace {

using nlohmann::json;

const json& need(const json& j, const std::string& key, const std::string& field) {
  if (!j.is_object() || !j.contains(key)) throw InputError(field + "." + key, "", "missing");
  return j.at(key);
}

double positive(const json& j, const std::string& key, const std::string& field) {
  const json& v = need(j, key, field);
  if (!v.is_number() || !(v.get<double>() > 0) || !std::isfinite(v.get<double>())) {
    throw InputError(field + "." + key, v.dump(), "must be a positive number of metres");
  }
  return v.get<double>();
}

Eigen::Vector3d vec3(const json& j, const std::string& field) {
  if (!j.is_array() || j.size() != 3)
    throw InputError(field, j.dump(), "must be an array of 3 numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[static_cast<std::size_t>(i)].is_number())
      throw InputError(field, j.dump(), "must be an array of 3 numbers");
    v[i] = j[static_cast<std::size_t>(i)].get<double>();
  }
  return v;
}

std::array<std::uint8_t, 3> rgb(const json& j, const std::string& field) {
  if (!j.is_array() || j.size() != 3)
    throw InputError(field, j.dump(), "must be [r, g, b] with values 0-255");
  std::array<std::uint8_t, 3> c{};
  for (std::size_t i = 0; i < 3; ++i) {
    if (!j[i].is_number_integer() || j[i].get<int>() < 0 || j[i].get<int>() > 255) {
      throw InputError(field, j.dump(), "must be [r, g, b] with values 0-255");
    }
    c[i] = static_cast<std::uint8_t>(j[i].get<int>());
  }
  return c;
}

ObjectPart parse_part(const json& j, const std::string& field) {
  ObjectPart p;
  const std::string shape =
      need(j, "shape", field).is_string() ? j.at("shape").get<std::string>() : j.at("shape").dump();
  if (shape == "box") {
    p.shape = Shape::kBox;
    p.size = vec3(need(j, "size", field), field + ".size");
    if ((p.size.array() <= 0).any())
      throw InputError(field + ".size", j.at("size").dump(), "edges must be positive, m");
  } else if (shape == "cylinder") {
    p.shape = Shape::kCylinder;
    const double r = positive(j, "radius", field);
    p.size = Eigen::Vector3d(2 * r, 2 * r, positive(j, "height", field));
  } else if (shape == "sphere") {
    p.shape = Shape::kSphere;
    const double r = positive(j, "radius", field);
    p.size = Eigen::Vector3d::Constant(2 * r);
  } else {
    throw InputError(field + ".shape", shape, "must be box, cylinder or sphere");
  }
  p.pose = Eigen::Isometry3d::Identity();
  p.pose.translation() = vec3(need(j, "position", field), field + ".position");
  if (j.contains("rpy")) {
    const Eigen::Vector3d rpy = vec3(j.at("rpy"), field + ".rpy");
    p.pose.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                       Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                       Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                          .toRotationMatrix();
  }
  return p;
}

}  // namespace

ObjectCatalog parse_object_catalog(const std::string& json_text) {
  json root;
  try {
    root = json::parse(json_text);
  } catch (const json::parse_error& e) {
    throw InputError("objects", "", std::string("not JSON: ") + e.what());
  }
  const json& format = need(root, "format", "catalogue");
  if (format != "pbd.objects") throw InputError("format", format.dump(), "must be \"pbd.objects\"");
  const json& version = need(root, "version", "catalogue");
  if (version != 1) throw InputError("version", version.dump(), "this build reads version 1");
  const json& objects = need(root, "objects", "catalogue");
  if (!objects.is_array() || objects.empty())
    throw InputError("objects", objects.dump(), "must be a non-empty array");
  ObjectCatalog cat;
  std::set<std::string> names;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const std::string field = "objects[" + std::to_string(i) + "]";
    const json& o = objects[i];
    ObjectTemplate m;
    const json& name = need(o, "name", field);
    if (!name.is_string() || name.get<std::string>().empty())
      throw InputError(field + ".name", name.dump(), "must be a non-empty string");
    m.name = name.get<std::string>();
    if (!names.insert(m.name).second)
      throw InputError(field + ".name", m.name, "duplicate object name");
    m.description = o.value("description", "");
    m.colour = rgb(need(o, "colour", field), field + ".colour");
    m.pattern_colour = o.contains("pattern_colour")
                           ? rgb(o.at("pattern_colour"), field + ".pattern_colour")
                           : m.colour;
    m.pattern_scale_m = o.contains("pattern_scale") ? positive(o, "pattern_scale", field) : 0.01;
    const json& parts = need(o, "parts", field);
    if (!parts.is_array() || parts.empty())
      throw InputError(field + ".parts", parts.dump(), "must be a non-empty array");
    for (std::size_t k = 0; k < parts.size(); ++k) {
      m.parts.push_back(parse_part(parts[k], field + ".parts[" + std::to_string(k) + "]"));
    }
    cat.objects.push_back(std::move(m));
  }
  return cat;
}

ObjectCatalog load_object_catalog(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("path", path, "cannot read the object catalogue");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_object_catalog(ss.str());
}

std::string default_data_dir() {
  if (const char* dir = std::getenv("PBD_DATA_DIR"); dir != nullptr && *dir != '\0') return dir;
  return PBD_DATA_DIR;
}

std::string default_object_catalog_path() { return default_data_dir() + "/objects/objects.json"; }

}  // namespace pbd::api
