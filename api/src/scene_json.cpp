// JSON codecs of the scene description, rigid transforms and stereo rigs
// (scene.hpp).

#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

#include "ids.hpp"
#include "pbd/api/format.hpp"
#include "pbd/api/json_reader.hpp"
#include "pbd/api/scene.hpp"

namespace pbd::api {

using nlohmann::json;

namespace {

json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

// A position or size in the table frame: 3 numbers within its extent, the
// error naming the coordinate.
Eigen::Vector3d within_extent(const JsonReader& v) {
  const auto xyz = v.array(3);
  Eigen::Vector3d out;
  for (int k = 0; k < 3; ++k) {
    const JsonReader& c = xyz[static_cast<std::size_t>(k)];
    out[k] = c.number();
    if (std::abs(out[k]) > kMaxSceneExtent_m) {
      c.fail("expected a value within ±" + format_number("%g", kMaxSceneExtent_m) +
             " m (the table frame's extent)");
    }
  }
  return out;
}

SceneObjectEntry read_scene_object(const JsonReader& in, std::set<std::string>& ids) {
  in.object({"id", "label", "position", "yaw", "dimensions", "hue_histogram"});
  SceneObjectEntry o;
  const JsonReader id = in.at("id");
  o.id = id.string();
  if (!detail::valid_id(o.id, 64)) id.fail("expected 1-64 characters of [A-Za-z0-9_.:-]");
  if (!ids.insert(o.id).second) id.fail("duplicate object id");
  const JsonReader label = in.at("label");
  o.label = label.string();
  if (o.label.empty()) label.fail("expected a catalogue name or \"unknown\"");
  o.position = within_extent(in.at("position"));
  o.yaw = in.number_or("yaw", o.yaw);
  if (const auto d = in.find("dimensions")) {
    o.dimensions = within_extent(*d);
    if ((o.dimensions.array() < 0).any()) d->fail("expected dimensions >= 0");
  }
  if (const auto hue = in.find("hue_histogram")) {
    const auto bins = hue->array(kHueBins);
    for (std::size_t i = 0; i < bins.size(); ++i) o.hue_histogram[i] = bins[i].number(0, 1);
  }
  return o;
}

json camera_json(const PinholeCamera& c) {
  return {{"width", c.width}, {"height", c.height}, {"fx", c.fx},
          {"fy", c.fy},       {"cx", c.cx},         {"cy", c.cy}};
}

PinholeCamera read_camera(const JsonReader& in) {
  in.object({"width", "height", "fx", "fy", "cx", "cy"});
  PinholeCamera c;
  const auto pixels = [&](const char* key) {
    const JsonReader v = in.at(key);
    const int x = v.integer();
    if (x <= 0) v.fail("expected a positive number of pixels");
    return x;
  };
  c.width = pixels("width");
  c.height = pixels("height");
  c.fx = in.at("fx").positive("a positive focal length");
  c.fy = in.at("fy").positive("a positive focal length");
  c.cx = in.at("cx").number();
  c.cy = in.at("cy").number();
  return c;
}

Eigen::Isometry3d read_pose(const JsonReader& in) {
  in.object({"translation", "rotation_xyzw"});
  const JsonReader rotation = in.at("rotation_xyzw");
  const auto r = rotation.numbers(4);
  Eigen::Quaterniond q(r[3], r[0], r[1], r[2]);
  if (std::abs(q.norm() - 1.0) > 1e-3) rotation.fail("expected a unit quaternion");
  q.normalize();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = q.toRotationMatrix();
  pose.translation() = in.at("translation").vec3();
  return pose;
}

}  // namespace

json to_json(const SceneDescription& s) {
  json objects = json::array();
  for (const auto& o : s.objects) {
    objects.push_back({{"id", o.id},
                       {"label", o.label},
                       {"position", vec(o.position)},
                       {"yaw", o.yaw},
                       {"dimensions", vec(o.dimensions)},
                       {"hue_histogram", o.hue_histogram}});
  }
  return {{"objects", objects},
          {"octomap_path", s.octomap_path},
          {"revision", s.revision},
          {"stamp_s", s.stamp_s}};
}

SceneDescription scene_from_json(const json& j, const std::string& path) {
  const JsonReader in(j, path);
  in.object({"objects", "octomap_path", "revision", "stamp_s"});
  SceneDescription s;
  std::set<std::string> ids;
  for (const auto& o : in.at("objects").array()) s.objects.push_back(read_scene_object(o, ids));
  s.octomap_path = in.string_or("octomap_path", s.octomap_path);
  s.revision =
      in.get_or("revision", s.revision, [](const JsonReader& r) { return r.unsigned_integer(); });
  s.stamp_s = in.number_or("stamp_s", s.stamp_s);
  return s;
}

json to_json(const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.linear());
  return {{"translation", vec(pose.translation())},
          {"rotation_xyzw", json::array({q.x(), q.y(), q.z(), q.w()})}};
}

Eigen::Isometry3d pose_from_json(const json& j, const std::string& path) {
  return read_pose(JsonReader(j, path));
}

json to_json(const StereoRig& rig) {
  return {{"left", camera_json(rig.left)},
          {"right", camera_json(rig.right)},
          {"left_from_right", to_json(rig.left_from_right)},
          {"table_from_left", to_json(rig.table_from_left)}};
}

StereoRig stereo_rig_from_json(const json& j, const std::string& path) {
  const JsonReader in(j, path);
  in.object({"left", "right", "left_from_right", "table_from_left"});
  StereoRig rig;
  rig.left = read_camera(in.at("left"));
  rig.right = read_camera(in.at("right"));
  const JsonReader left_from_right = in.at("left_from_right");
  rig.left_from_right = read_pose(left_from_right);
  rig.table_from_left = read_pose(in.at("table_from_left"));
  if (rig.baseline_m() <= 0) left_from_right.fail("expected a non-zero baseline");
  return rig;
}

}  // namespace pbd::api
