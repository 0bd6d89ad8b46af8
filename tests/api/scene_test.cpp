// The scene codec: round trip, errors that name the field, and agreement
// with api/schemas/scene.schema.json.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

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
  EXPECT_EQ(with([](json& k) { k["objects"][0]["position"] = {0.0, 1.0}; }), "scene.objects[0].position");
  EXPECT_EQ(with([](json& k) { k["objects"][0]["position"][1] = "x"; }), "scene.objects[0].position[1]");
  EXPECT_EQ(with([](json& k) { k["objects"][1]["dimensions"][2] = -0.1; }), "scene.objects[1].dimensions");
  EXPECT_EQ(with([](json& k) { k["objects"][0]["hue_histogram"][4] = 2.0; }), "scene.objects[0].hue_histogram[4]");
  EXPECT_EQ(with([](json& k) { k["objects"][0]["colour"] = "red"; }), "scene.objects[0].colour");
  EXPECT_EQ(with([](json& k) { k["revision"] = -1; }), "scene.revision");
  EXPECT_EQ(with([](json& k) { k["objects"][0]["label"] = ""; }), "scene.objects[0].label");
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
}

}  // namespace
