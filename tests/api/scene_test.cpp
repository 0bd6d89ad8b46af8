// The scene codec: round trip, errors that name the field, and agreement
// with api/schemas/scene.schema.json.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "json_mutations.hpp"
#include "json_schema.hpp"
#include "pbd/api/error.hpp"
#include "pbd/api/scene.hpp"

namespace {

using nlohmann::json;
using pbd::api::InputError;
using pbd::api::SceneDescription;

SceneDescription sample() {
  SceneDescription s;
  s.octomap_path = "/tmp/table.bt";
  s.revision = 7;
  s.stamp_s = 12.5;
  pbd::api::SceneObjectEntry cup;
  cup.id = "cup";
  cup.label = "cup";
  cup.position = {0.1, -0.2, 0.0};
  cup.yaw = 0.3;
  cup.hue_histogram[2] = 0.75;
  cup.hue_histogram[3] = 0.25;
  pbd::api::SceneObjectEntry box;
  box.id = "obj1";
  box.label = "unknown";
  box.position = {-0.2, 0.1, 0.0};
  box.dimensions = {0.05, 0.06, 0.1};
  s.objects = {cup, box};
  return s;
}

std::string field_of(const json& j) {
  try {
    (void)pbd::api::scene_from_json(j, "scene");
  } catch (const InputError& e) {
    return e.field();
  }
  return "(accepted)";
}

TEST(SceneCodecTest, RoundTrips) {
  const auto s = sample();
  const auto back = pbd::api::scene_from_json(pbd::api::to_json(s));
  ASSERT_EQ(back.objects.size(), 2u);
  EXPECT_EQ(back.objects[0].id, "cup");
  EXPECT_EQ(back.objects[1].label, "unknown");
  EXPECT_TRUE(back.objects[0].position.isApprox(s.objects[0].position));
  EXPECT_DOUBLE_EQ(back.objects[0].yaw, 0.3);
  EXPECT_TRUE(back.objects[1].dimensions.isApprox(s.objects[1].dimensions));
  EXPECT_EQ(back.objects[0].hue_histogram, s.objects[0].hue_histogram);
  EXPECT_EQ(back.octomap_path, s.octomap_path);
  EXPECT_EQ(back.revision, 7u);
  EXPECT_DOUBLE_EQ(back.stamp_s, 12.5);
}

TEST(SceneCodecTest, OptionalMembersMayBeLeftOut) {
  const json j = {{"objects", {{{"id", "cup"}, {"label", "cup"}, {"position", {0.0, 0.0, 0.0}}}}}};
  const auto s = pbd::api::scene_from_json(j);
  ASSERT_EQ(s.objects.size(), 1u);
  EXPECT_EQ(s.objects[0].yaw, 0.0);
  EXPECT_TRUE(s.octomap_path.empty());
}

TEST(SceneCodecTest, ErrorsNameTheField) {
  json j = pbd::api::to_json(sample());
  EXPECT_EQ(field_of(j), "(accepted)");
  auto with = [&](auto edit) {
    json k = j;
    edit(k);
    return field_of(k);
  };
  EXPECT_EQ(with([](json& k) { k.erase("objects"); }), "scene.objects");
  EXPECT_EQ(with([](json& k) { k["objects"][1]["id"] = "cup"; }), "scene.objects[1].id");
  EXPECT_EQ(with([](json& k) { k["objects"][0]["id"] = "a b"; }), "scene.objects[0].id");
  EXPECT_EQ(with([](json& k) {
              k["objects"][0]["position"] = {0.0, 1.0};
            }),
            "scene.objects[0].position");
  EXPECT_EQ(with([](json& k) { k["objects"][0]["position"][1] = "x"; }),
            "scene.objects[0].position[1]");
  EXPECT_EQ(with([](json& k) { k["objects"][1]["dimensions"][2] = -0.1; }),
            "scene.objects[1].dimensions");
  // Beyond the table frame's extent (api::kMaxSceneExtent_m); the limit itself is accepted.
  EXPECT_EQ(with([](json& k) { k["objects"][0]["position"][0] = 1e308; }),
            "scene.objects[0].position[0]");
  EXPECT_EQ(with([](json& k) { k["objects"][0]["position"][2] = -10.01; }),
            "scene.objects[0].position[2]");
  EXPECT_EQ(with([](json& k) { k["objects"][1]["dimensions"][1] = 1e300; }),
            "scene.objects[1].dimensions[1]");
  EXPECT_EQ(with([](json& k) { k["objects"][0]["position"][1] = -10.0; }), "(accepted)");
  EXPECT_EQ(with([](json& k) { k["objects"][0]["hue_histogram"][4] = 2.0; }),
            "scene.objects[0].hue_histogram[4]");
  EXPECT_EQ(with([](json& k) { k["objects"][0]["colour"] = "red"; }), "scene.objects[0].colour");
  EXPECT_EQ(with([](json& k) { k["revision"] = -1; }), "scene.revision");
  EXPECT_EQ(with([](json& k) { k["objects"][0]["label"] = ""; }), "scene.objects[0].label");
}

// Seeded mutations of a valid scene: read, or refused with an InputError
// naming a field; never another exception (which a service would answer 500).
TEST(SceneCodecTest, MutatedScenesAreReadOrRefusedByName) {
  pbd::test::JsonMutations mutations(pbd::api::to_json(sample()), 1213);
  const auto out = pbd::test::read_mutations<InputError>(
      mutations, 2000,
      [](const std::string& input) {
        // Text that is not JSON at all the services' body parsing refuses before the codec.
        const json j = json::parse(input, nullptr, false);
        if (j.is_discarded()) throw InputError("scene", input, "not JSON");
        (void)pbd::api::scene_from_json(j, "scene");
      },
      [](const InputError& e, int trial) {
        EXPECT_EQ(e.field().rfind("scene", 0), 0u) << "trial " << trial << ": " << e.what();
      });
  EXPECT_GT(out.accepted, 50);
  EXPECT_GT(out.refused, 500);
}

TEST(SceneSchemaTest, WriterOutputConformsAndBadInputIsRejected) {
  const pbd::test::JsonSchema schema(std::string(PBD_SCHEMA_DIR) + "/scene.schema.json");
  EXPECT_EQ(schema.validate(pbd::api::to_json(sample())), std::vector<std::string>{});
  json bad = pbd::api::to_json(sample());
  bad["objects"][0]["position"] = {1.0};
  EXPECT_FALSE(schema.validate(bad).empty());
  bad = pbd::api::to_json(sample());
  bad["objects"][0]["extra"] = 1;
  EXPECT_FALSE(schema.validate(bad).empty());
  bad = pbd::api::to_json(sample());
  bad["objects"][1]["dimensions"][0] = 10.5;
  EXPECT_FALSE(schema.validate(bad).empty()) << "the codec's extent limit is the schema's";
  bad = pbd::api::to_json(sample());
  bad["objects"][1]["position"][0] = -10.5;
  EXPECT_FALSE(schema.validate(bad).empty()) << "the codec's extent limit is the schema's";
}

}  // namespace

namespace {

TEST(GeometryCodecTest, PoseAndRigRoundTrip) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(0.1, -0.2, 0.9);
  EXPECT_TRUE(pbd::api::pose_from_json(pbd::api::to_json(pose)).isApprox(pose, 1e-12));
  pbd::api::PinholeCamera cam{280, 200, 300.0, 300.0, 139.5, 99.5};
  const auto rig = pbd::api::StereoRig::rectified(cam, 0.12, pose);
  const auto back = pbd::api::stereo_rig_from_json(pbd::api::to_json(rig));
  EXPECT_EQ(back.left.width, 280);
  EXPECT_DOUBLE_EQ(back.right.cx, 139.5);
  EXPECT_NEAR(back.baseline_m(), 0.12, 1e-12);
  EXPECT_TRUE(back.table_from_left.isApprox(pose, 1e-12));
}

TEST(GeometryCodecTest, BadRigsNameTheField) {
  pbd::api::PinholeCamera cam{280, 200, 300.0, 300.0, 139.5, 99.5};
  const json good =
      pbd::api::to_json(pbd::api::StereoRig::rectified(cam, 0.12, Eigen::Isometry3d::Identity()));
  auto field = [&](auto edit) {
    json k = good;
    edit(k);
    try {
      (void)pbd::api::stereo_rig_from_json(k, "calibration");
    } catch (const InputError& e) {
      return e.field();
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(field([](json&) {}), "(accepted)");
  EXPECT_EQ(field([](json& k) { k["left"]["fx"] = 0; }), "calibration.left.fx");
  EXPECT_EQ(field([](json& k) { k["right"]["width"] = -3; }), "calibration.right.width");
  EXPECT_EQ(field([](json& k) {
              k["table_from_left"]["rotation_xyzw"] = {0, 0, 0, 2};
            }),
            "calibration.table_from_left.rotation_xyzw");
  EXPECT_EQ(field([](json& k) {
              k["left_from_right"]["translation"] = {0, 0, 0};
            }),
            "calibration.left_from_right");
  EXPECT_EQ(field([](json& k) { k.erase("left"); }), "calibration.left");
}

}  // namespace
