#include "pbd/api/objects.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "pbd/api/error.hpp"
#include "pbd/api/json_reader.hpp"

#ifndef PBD_DATA_DIR
#define PBD_DATA_DIR "data"
#endif

namespace pbd::api {

using nlohmann::json;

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

// The catalogue's keys are not checked against a list: "source", "units"
// and "frame" are free notes for people (data/objects/README.md).

constexpr std::string_view kMetres = "a positive number of metres";

std::array<std::uint8_t, 3> rgb(const JsonReader& in) {
  const auto c = in.array(3);
  return {static_cast<std::uint8_t>(c[0].integer(0, 255)),
          static_cast<std::uint8_t>(c[1].integer(0, 255)),
          static_cast<std::uint8_t>(c[2].integer(0, 255))};
}

std::optional<Shape> shape_from_string(std::string_view s) {
  for (const Shape shape : {Shape::kBox, Shape::kCylinder, Shape::kSphere})
    if (to_string(shape) == s) return shape;
  return std::nullopt;
}

ObjectPart read_part(const JsonReader& in) {
  in.object();
  ObjectPart p;
  p.shape = in.at("shape").name<Shape>(shape_from_string, "shape", {"box", "cylinder", "sphere"});
  switch (p.shape) {
    case Shape::kBox: {
      const JsonReader size = in.at("size");
      p.size = size.vec3();
      if ((p.size.array() <= 0).any()) size.fail("edges must be positive, m");
      break;
    }
    case Shape::kCylinder: {
      const double r = in.at("radius").positive(kMetres);
      p.size = Eigen::Vector3d(2 * r, 2 * r, in.at("height").positive(kMetres));
      break;
    }
    case Shape::kSphere:
      p.size = Eigen::Vector3d::Constant(2 * in.at("radius").positive(kMetres));
      break;
  }
  p.pose = Eigen::Isometry3d::Identity();
  p.pose.translation() = in.at("position").vec3();
  if (const auto rpy_in = in.find("rpy")) {
    const Eigen::Vector3d rpy = rpy_in->vec3();
    p.pose.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                       Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                       Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                          .toRotationMatrix();
  }
  return p;
}

ObjectTemplate read_object(const JsonReader& in, std::set<std::string>& names) {
  in.object();
  ObjectTemplate m;
  const JsonReader name = in.at("name");
  m.name = name.non_empty_string();
  if (!names.insert(m.name).second) name.fail("duplicate object name");
  m.description = in.string_or("description", "");
  m.colour = rgb(in.at("colour"));
  m.pattern_colour = in.get_or("pattern_colour", m.colour, rgb);
  m.pattern_scale_m =
      in.get_or("pattern_scale", 0.01, [](const JsonReader& v) { return v.positive(kMetres); });
  for (const auto& part : in.at("parts").non_empty_array()) m.parts.push_back(read_part(part));
  return m;
}

}  // namespace

ObjectCatalog parse_object_catalog(const std::string& json_text) {
  const json root = parse_json(json_text, "objects");
  const JsonReader in(root);
  const JsonReader format = in.at("format");
  if (format.string() != "pbd.objects") format.fail("must be \"pbd.objects\"");
  const JsonReader version = in.at("version");
  if (version.integer() != 1) version.fail("this build reads version 1");
  ObjectCatalog cat;
  std::set<std::string> names;
  for (const auto& o : in.at("objects").non_empty_array())
    cat.objects.push_back(read_object(o, names));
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
