// api::JsonReader, the one reader of JSON input: every accessor on good and
// bad input, the field path and the message of each error, and its results
// cross-checked against plain nlohmann access on the same documents.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

#include "json_mutations.hpp"
#include "pbd/api/error.hpp"
#include "pbd/api/json_reader.hpp"

namespace {

using nlohmann::json;
using pbd::api::InputError;
using pbd::api::JsonReader;

// The InputError `f` throws: field, value and reason. A test fails when
// it throws nothing or anything else.
struct Caught {
  std::string field, value, reason, what;
};
Caught error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return {e.field(), e.value(), e.reason(), e.what()};
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an InputError: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no error";
  return {};
}

const json& doc() {
  static const json d = json::parse(R"({
    "name": "cup", "empty": "", "count": 3, "negative": -4, "ratio": 0.25,
    "big": 18446744073709551615, "wide": 4294967297, "flag": true, "nothing": null,
    "position": [0.1, -0.2, 0.3], "hue": [1, 2.5, 3], "mixed": [1, "x", 3],
    "list": [{"id": "a"}, {"id": "b", "hand": "left"}],
    "nested": {"deep": {"value": 7}}, "counts": {"wrap": 2, "sphere": 1}
  })");
  return d;
}

enum class Side { kLeft, kRight };
std::optional<Side> side_from_string(std::string_view s) {
  if (s == "left") return Side::kLeft;
  if (s == "right") return Side::kRight;
  return std::nullopt;
}

TEST(JsonReaderTest, PathsJoinKeysAndIndices) {
  const JsonReader in(doc());
  EXPECT_EQ(in.path(), "");
  EXPECT_EQ(in.field(), "(document)");
  EXPECT_EQ(in.at("nested").at("deep").at("value").path(), "nested.deep.value");
  EXPECT_EQ(in.at("list").array()[1].at("hand").path(), "list[1].hand");
  const JsonReader prefixed(doc(), "request");
  EXPECT_EQ(prefixed.at("list").array()[0].at("id").field(), "request.list[0].id");
  EXPECT_EQ(&in.at("name").raw(), &doc().at("name")) << "a reader refers, it does not copy";
}

TEST(JsonReaderTest, ObjectChecksTypeAndAllowedKeys) {
  const JsonReader in(doc());
  EXPECT_NO_THROW(in.object());
  EXPECT_NO_THROW(in.at("nested").object({"deep"}));
  auto e = error_of([&] { (void)in.at("position").object(); });
  EXPECT_EQ(e.field, "position");
  EXPECT_EQ(e.reason, "expected an object, got an array");
  e = error_of([&] { (void)in.at("counts").object({"wrap", "precision"}); });
  EXPECT_EQ(e.field, "counts.sphere");
  EXPECT_EQ(e.reason, "unknown field (allowed: wrap, precision)");
  const json array = json::parse("[1]");
  e = error_of([&] { (void)JsonReader(array).object(); });
  EXPECT_EQ(e.field, "(document)");
}

TEST(JsonReaderTest, AtHasFindAndMembers) {
  const JsonReader in(doc());
  EXPECT_EQ(in.at("nested").at("deep").at("value").integer(), 7);
  EXPECT_TRUE(in.at("nothing").is_null()) << "at() gives a null member";
  auto e = error_of([&] { (void)in.at("nested").at("shallow"); });
  EXPECT_EQ(e.field, "nested.shallow");
  EXPECT_EQ(e.value, "");
  EXPECT_EQ(e.reason, "required field is missing");
  EXPECT_EQ(e.what, "nested.shallow: required field is missing") << "no value, no \" = ''\"";
  e = error_of([&] { (void)in.at("name").at("x"); });
  EXPECT_EQ(e.field, "name") << "a member of a non-object is an error on the non-object";

  EXPECT_TRUE(in.has("name"));
  EXPECT_FALSE(in.has("nothing")) << "null counts as left out";
  EXPECT_FALSE(in.has("absent"));
  EXPECT_EQ(error_of([&] { (void)in.at("hue").has("x"); }).field, "hue");
  ASSERT_TRUE(in.find("count").has_value());
  EXPECT_EQ(in.find("count")->path(), "count");
  EXPECT_FALSE(in.find("nothing").has_value());

  const auto m = in.at("counts").members();
  ASSERT_EQ(m.size(), 2u);
  // nlohmann's objects are sorted by key: the reader keeps that order.
  EXPECT_EQ(m[0].first, "sphere");
  EXPECT_EQ(m[0].second.path(), "counts.sphere");
  EXPECT_EQ(m[1].second.integer(), 2);
  EXPECT_EQ(error_of([&] { (void)in.at("list").members(); }).field, "list");
}

TEST(JsonReaderTest, ArraysCheckTypeAndSize) {
  const JsonReader in(doc());
  EXPECT_EQ(in.at("list").array().size(), 2u);
  EXPECT_EQ(in.at("position").array(3).size(), 3u);
  EXPECT_EQ(in.at("position").array(1, 3).size(), 3u);
  EXPECT_EQ(in.at("position").non_empty_array().size(), 3u);
  auto e = error_of([&] { (void)in.at("name").array(); });
  EXPECT_EQ(e.field, "name");
  EXPECT_EQ(e.value, "cup");
  EXPECT_EQ(e.reason, "expected an array, got a string");
  e = error_of([&] { (void)in.at("position").array(2); });
  EXPECT_EQ(e.reason, "expected 2 elements, got 3");
  e = error_of([&] { (void)in.at("position").array(1, 1); });
  EXPECT_EQ(e.reason, "expected 1 to 1 element, got 3");
  const json empty = json::array();
  e = error_of([&] { (void)JsonReader(empty, "parts").non_empty_array(); });
  EXPECT_EQ(e.field, "parts");
  EXPECT_EQ(e.reason, "expected a non-empty array");
}

TEST(JsonReaderTest, NumbersVec3AndArraysOfNumbers) {
  const JsonReader in(doc());
  EXPECT_EQ(in.at("ratio").number(), 0.25);
  EXPECT_EQ(in.at("count").number(), 3.0) << "an integer is a number";
  EXPECT_EQ(in.at("ratio").number(0, 1), 0.25);
  EXPECT_EQ(in.at("ratio").positive(), 0.25);
  EXPECT_EQ(in.at("hue").numbers(), (std::vector<double>{1, 2.5, 3}));
  EXPECT_EQ(in.at("hue").numbers(3).size(), 3u);
  EXPECT_TRUE(in.at("position").vec3().isApprox(Eigen::Vector3d(0.1, -0.2, 0.3)));

  auto e = error_of([&] { (void)in.at("name").number(); });
  EXPECT_EQ(e.reason, "expected a number, got a string");
  e = error_of([&] { (void)in.at("count").number(0, 1); });
  EXPECT_EQ(e.field, "count");
  EXPECT_EQ(e.value, "3");
  EXPECT_EQ(e.reason, "expected a number in [0, 1]");
  e = error_of([&] { (void)in.at("negative").positive("a positive focal length, px"); });
  EXPECT_EQ(e.reason, "expected a positive focal length, px");
  EXPECT_EQ(error_of([&] { (void)in.at("nothing").positive(); }).reason,
            "expected a number, got null");
  e = error_of([&] { (void)in.at("mixed").numbers(); });
  EXPECT_EQ(e.field, "mixed[1]") << "the element is named";
  e = error_of([&] { (void)in.at("hue").numbers(12); });
  EXPECT_EQ(e.field, "hue");
  EXPECT_EQ(e.reason, "expected 12 elements, got 3");
  EXPECT_EQ(error_of([&] { (void)in.at("mixed").vec3(); }).field, "mixed[1]");
  EXPECT_EQ(error_of([&] { (void)in.at("hue").at("x"); }).reason,
            "expected an object, got an array");

  // A document built in code can hold what parsed JSON cannot.
  const json nan = {{"x", std::nan("")}, {"inf", std::numeric_limits<double>::infinity()}};
  EXPECT_EQ(error_of([&] { (void)JsonReader(nan).at("x").number(); }).reason,
            "expected a finite number");
  EXPECT_EQ(error_of([&] { (void)JsonReader(nan).at("inf").positive(); }).field, "inf");
}

TEST(JsonReaderTest, IntegersCheckTypeAndRange) {
  const JsonReader in(doc());
  EXPECT_EQ(in.at("count").integer(), 3);
  EXPECT_EQ(in.at("negative").integer(), -4);
  EXPECT_EQ(in.at("count").integer(1, 3), 3);
  EXPECT_EQ(in.at("negative").integer(-4, -1), -4);
  auto e = error_of([&] { (void)in.at("ratio").integer(); });
  EXPECT_EQ(e.reason, "expected an integer, got a number");
  EXPECT_EQ(error_of([&] { (void)in.at("wide").integer(); }).reason, "integer out of range");
  EXPECT_EQ(error_of([&] { (void)in.at("big").integer(); }).reason, "integer out of range");
  e = error_of([&] { (void)in.at("count").integer(0, 2); });
  EXPECT_EQ(e.reason, "expected an integer in [0, 2]");
  EXPECT_EQ(error_of([&] { (void)in.at("negative").integer(0, 9); }).value, "-4");
  EXPECT_EQ(error_of([&] { (void)in.at("count").integer(-9, -1); }).field, "count");
  EXPECT_EQ(error_of([&] { (void)in.at("big").integer(0, 9); }).field, "big");

  EXPECT_EQ(in.at("big").unsigned_integer(), std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(in.at("count").unsigned_integer(), 3u);
  e = error_of([&] { (void)in.at("negative").unsigned_integer(); });
  EXPECT_EQ(e.reason, "expected an integer >= 0");
  EXPECT_EQ(error_of([&] { (void)in.at("ratio").unsigned_integer(); }).reason,
            "expected an integer, got a number");
}

TEST(JsonReaderTest, BooleansStringsAndNames) {
  const JsonReader in(doc());
  EXPECT_TRUE(in.at("flag").boolean());
  EXPECT_EQ(error_of([&] { (void)in.at("count").boolean(); }).reason,
            "expected true or false, got a number");
  EXPECT_EQ(in.at("name").string(), "cup");
  EXPECT_EQ(in.at("empty").string(), "");
  EXPECT_EQ(error_of([&] { (void)in.at("flag").string(); }).reason,
            "expected a string, got a boolean");
  EXPECT_EQ(in.at("name").non_empty_string(), "cup");
  EXPECT_EQ(error_of([&] { (void)in.at("empty").non_empty_string(); }).reason,
            "expected a non-empty string");

  const JsonReader hand = in.at("list").array()[1].at("hand");
  EXPECT_EQ(hand.name<Side>(side_from_string, "hand", {"left", "right"}), Side::kLeft);
  const auto e = error_of([&] {
    (void)in.at("name").name<Side>(side_from_string, "hand", {"left", "right"});
  });
  EXPECT_EQ(e.field, "name");
  EXPECT_EQ(e.value, "cup");
  EXPECT_EQ(e.reason, "unknown hand (expected one of: left, right)");
  EXPECT_EQ(e.what, "name = 'cup': unknown hand (expected one of: left, right)");
}

TEST(JsonReaderTest, OptionalMembersTakeDefaultsButMustBeValidWhenGiven) {
  const JsonReader in(doc());
  EXPECT_EQ(in.number_or("ratio", 9), 0.25);
  EXPECT_EQ(in.number_or("absent", 9), 9);
  EXPECT_EQ(in.number_or("nothing", 9), 9) << "null is left out";
  EXPECT_EQ(in.integer_or("count", 0), 3);
  EXPECT_EQ(in.integer_or("absent", -1), -1);
  EXPECT_TRUE(in.boolean_or("flag", false));
  EXPECT_TRUE(in.boolean_or("absent", true));
  EXPECT_EQ(in.string_or("name", "x"), "cup");
  EXPECT_EQ(in.string_or("absent", "x"), "x");
  EXPECT_EQ(in.optional_string("name"), "cup");
  EXPECT_FALSE(in.optional_string("nothing").has_value());
  EXPECT_EQ(in.get_or("position", Eigen::Vector3d::Zero().eval(),
                      [](const JsonReader& v) { return v.vec3(); })
                .y(),
            -0.2);
  EXPECT_EQ(in.get_or("absent", 5u, [](const JsonReader& v) { return v.unsigned_integer(); }), 5u);

  EXPECT_EQ(error_of([&] { (void)in.number_or("name", 0); }).field, "name");
  EXPECT_EQ(error_of([&] { (void)in.integer_or("ratio", 0); }).field, "ratio");
  EXPECT_EQ(error_of([&] { (void)in.boolean_or("count", false); }).field, "count");
  EXPECT_EQ(error_of([&] { (void)in.string_or("count", ""); }).field, "count");
  EXPECT_EQ(error_of([&] { (void)in.optional_string("flag"); }).field, "flag");
  EXPECT_EQ(error_of([&] { (void)in.at("hue").number_or("x", 0); }).field, "hue");
}

TEST(JsonReaderTest, FailNamesTheValueAndCutsLongOnes) {
  const json long_text = std::string(200, 'x');
  const auto e = error_of([&] { JsonReader(long_text, "note").fail("too long"); });
  EXPECT_EQ(e.field, "note");
  EXPECT_EQ(e.value.size(), 80u);
  EXPECT_EQ(e.value.substr(77), "...");
  EXPECT_EQ(e.reason, "too long");
  EXPECT_EQ(error_of([&] { JsonReader(doc()).at("position").fail("no"); }).value, "[0.1,-0.2,0.3]");
}

TEST(JsonReaderTest, ParseJsonNamesTheField) {
  EXPECT_EQ(pbd::api::parse_json(R"({"a": 1})").at("a"), 1);
  auto e = error_of([] { (void)pbd::api::parse_json("{\"a\": ", "request_json"); });
  EXPECT_EQ(e.field, "request_json");
  EXPECT_EQ(e.value, "{\"a\": ");
  EXPECT_EQ(e.reason.rfind("not JSON: ", 0), 0u) << e.reason;
  EXPECT_EQ(error_of([] { (void)pbd::api::parse_json(""); }).field, "(document)");
}

TEST(JsonReaderTest, PrefixedErrorsKeepValueAndReason) {
  const InputError e("actions[0].hand.value", "middle", "unknown hand");
  const InputError p = e.prefixed("model");
  EXPECT_EQ(p.field(), "model.actions[0].hand.value");
  EXPECT_EQ(p.value(), "middle");
  EXPECT_EQ(p.reason(), "unknown hand");
  EXPECT_EQ(std::string(p.what()), "model.actions[0].hand.value = 'middle': unknown hand");
  EXPECT_EQ(InputError("[2].x", "", "r").prefixed("rows").field(), "rows[2].x");
  EXPECT_EQ(InputError("(document)", "[]", "r").prefixed("model").field(), "model");
  EXPECT_EQ(InputError("a", "", "r").prefixed("").field(), "a");
}

// The reader's values are nlohmann's values: every number, integer, string
// and boolean of a document read both ways, recursively.
void cross_check(const json& j, const JsonReader& in) {
  if (j.is_object()) {
    for (const auto& [key, reader] : in.members()) {
      EXPECT_EQ(reader.path(), in.path().empty() ? key : in.path() + "." + key);
      cross_check(j.at(key), reader);
    }
    return;
  }
  if (j.is_array()) {
    const auto items = in.array(j.size());
    for (std::size_t i = 0; i < j.size(); ++i) cross_check(j[i], items[i]);
    return;
  }
  if (j.is_boolean()) {
    EXPECT_EQ(in.boolean(), j.get<bool>()) << in.path();
  }
  if (j.is_string()) {
    EXPECT_EQ(in.string(), j.get<std::string>()) << in.path();
  }
  if (j.is_number()) {
    EXPECT_EQ(in.number(), j.get<double>()) << in.path();
  }
  if (j.is_number_unsigned()) {
    EXPECT_EQ(in.unsigned_integer(), j.get<std::uint64_t>()) << in.path();
  }
  if (j.is_number_integer() && j.get<long long>() >= std::numeric_limits<int>::min() &&
      j.get<long long>() <= std::numeric_limits<int>::max() &&
      !(j.is_number_unsigned() && j.get<std::uint64_t>() > 2147483647u)) {
    EXPECT_EQ(in.integer(), j.get<int>()) << in.path();
  }
  if (j.is_null()) {
    EXPECT_TRUE(in.is_null()) << in.path();
  }
  EXPECT_EQ(&in.raw(), &j) << in.path();
}

TEST(JsonReaderTest, ValuesAgreeWithPlainNlohmannAccess) {
  cross_check(doc(), JsonReader(doc()));
  const json other = json::parse(R"({"a": [[1, 2], [3.5, -0.0]], "b": {"c": {"d": [true, null]}},
    "e": -9223372036854775808, "f": 1e308, "g": "ü"})");
  cross_check(other, JsonReader(other));
  const JsonReader in(other);
  EXPECT_EQ(in.at("a").array()[1].numbers(), other.at("a")[1].get<std::vector<double>>());
  EXPECT_EQ(in.at("f").number(), other.at("f").get<double>());
  EXPECT_EQ(in.at("b").at("c").at("d").array()[0].boolean(), other["b"]["c"]["d"][0].get<bool>());
  EXPECT_EQ(in.at("b").has("c"), other.at("b").contains("c"));
  EXPECT_EQ(in.at("b").has("z"), other.at("b").contains("z"));
}

// A reader over every mutation of a document throws InputError or nothing,
// never nlohmann's exceptions (which a service would turn into a 500).
TEST(JsonReaderTest, MutatedDocumentsOnlyThrowInputError) {
  pbd::test::JsonMutations mutations(doc(), 7);
  const auto read = [](const std::string& text) {
    const json j = pbd::api::parse_json(text);
    const JsonReader in(j);
    in.object({"name", "empty", "count", "negative", "ratio", "big", "wide", "flag", "nothing",
               "position", "hue", "mixed", "list", "nested", "counts"});
    (void)in.at("name").non_empty_string();
    (void)in.at("count").integer(0, 10);
    (void)in.at("negative").integer();
    (void)in.at("ratio").number(0, 1);
    (void)in.at("big").unsigned_integer();
    (void)in.at("flag").boolean();
    (void)in.at("position").vec3();
    (void)in.at("hue").numbers(3);
    for (const auto& item : in.at("list").non_empty_array()) {
      (void)item.object({"id", "hand"}).at("id").string();
      (void)item.string_or("hand", "left");
    }
    (void)in.at("nested").at("deep").at("value").integer();
    for (const auto& [k, v] : in.at("counts").members()) (void)v.unsigned_integer();
  };
  const auto outcome = pbd::test::read_mutations<InputError>(
      mutations, 400, read, [](const InputError& e, int trial) {
        EXPECT_FALSE(e.field().empty()) << "trial " << trial << ": " << e.what();
      });
  EXPECT_GT(outcome.refused, 200);
}

}  // namespace
