// Tests of proto/strict_json.h: parsing (malformed text, numbers JSON cannot hold),
// files, and ObjectReader's typed reads, fallbacks and unknown-key reports by path.
#include "proto/strict_json.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/core/test_helpers.h"
#include "tests/proto/proto_test_util.h"

namespace glint::proto {
namespace {

TEST(ParseJson, ParsesValidText) {
  const Json j = ParseJson(R"({"a": [1, 2.5, "x"], "b": {"c": null}})", "t");
  EXPECT_EQ(j["a"][0], 1);
  EXPECT_EQ(j["a"][1], 2.5);
  EXPECT_TRUE(j["b"]["c"].is_null());
}

TEST(ParseJson, MalformedTextNamesTheInput) {
  for (const char* bad : {"", "{", "{\"a\": }", "{'a': 1}", "[1, 2,]", "{\"a\": 1} trailing", "{\"a\": NaN}",
                          "{\"a\": Infinity}", "{\"a\": -Infinity}", "{\"a\": nan}"})
    EXPECT_TRUE(ThrowsInputError([&] { ParseJson(bad, "my.json"); }, {"my.json", "malformed JSON"})) << bad;
}

TEST(ParseJson, NumberOverflowIsInputError) {
  // JSON has no infinity; an overflowing literal must not escape as another exception type.
  EXPECT_TRUE(ThrowsInputError([] { ParseJson("{\"a\": 1e999}", "big.json"); }, {"big.json"}));
  EXPECT_TRUE(ThrowsInputError([] { ParseJson("[-1e400]", "big.json"); }, {"big.json"}));
}

TEST(JsonFiles, WriteThenReadRoundTrip) {
  glint::testing::TempDir dir;
  const std::string path = dir.File("x.json");
  const Json j = {{"k", {1, 2, 3}}, {"s", "text"}, {"f", 0.125}};
  WriteJsonFile(path, j);
  EXPECT_EQ(ReadJsonFile(path), j);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  ASSERT_FALSE(ss.str().empty());
  EXPECT_EQ(ss.str().back(), '\n');
  // Overwriting replaces the content.
  WriteJsonFile(path, Json{{"k", 2}});
  EXPECT_EQ(ReadJsonFile(path), (Json{{"k", 2}}));
}

TEST(JsonFiles, MissingAndMalformedFilesNameThePath) {
  glint::testing::TempDir dir;
  const std::string missing = dir.File("missing.json");
  EXPECT_TRUE(ThrowsInputError([&] { ReadJsonFile(missing); }, {missing}));
  const std::string bad = dir.File("bad.json");
  glint::testing::WriteTextFile(bad, "{\"a\": [1, 2");
  EXPECT_TRUE(ThrowsInputError([&] { ReadJsonFile(bad); }, {bad, "malformed"}));
  EXPECT_TRUE(ThrowsInputError([&] { WriteJsonFile(dir.File("no/such/dir/x.json"), Json::object()); }, {"x.json"}));
}

TEST(ObjectReader, RejectsNonObjects) {
  for (const Json& j : {Json::array(), Json(3), Json("s"), Json()})
    EXPECT_TRUE(ThrowsInputError([&] { ObjectReader r(j, "scene.mesh"); }, {"scene.mesh", "expected a JSON object"}));
}

TEST(ObjectReader, TypedReadsAndFallbacks) {
  const Json j = ParseJson(R"({"n": 2.5, "i": -3, "b": true, "s": "hi", "v": [1, 2, 3], "a": [4, 5]})", "t");
  ObjectReader r(j, "root");
  EXPECT_EQ(r.Number("n"), 2.5);
  EXPECT_EQ(r.Number("i"), -3.0);  // an integer is a number
  EXPECT_EQ(r.Int("i"), -3);
  EXPECT_TRUE(r.Bool("b", false));
  EXPECT_EQ(r.String("s"), "hi");
  EXPECT_EQ(r.Vec3("v"), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(r.Numbers("a"), (std::vector<double>{4, 5}));
  EXPECT_EQ(r.Number("absent", 7.0), 7.0);
  EXPECT_EQ(r.Int("absent", 8), 8);
  EXPECT_FALSE(r.Bool("absent", false));
  EXPECT_EQ(r.String("absent", "fb"), "fb");
  EXPECT_EQ(r.Vec3("absent", Eigen::Vector3d(9, 9, 9)), Eigen::Vector3d(9, 9, 9));
  EXPECT_TRUE(r.Has("n"));
  EXPECT_FALSE(r.Has("absent"));
  EXPECT_EQ(r.Path("x"), "root.x");
  EXPECT_NO_THROW(r.Finish());
}

TEST(ObjectReader, MissingRequiredKeyNamesItsPath) {
  const Json j = Json::object();
  ObjectReader r(j, "scene.lights");
  EXPECT_TRUE(ThrowsInputError([&] { r.Number("count"); }, {"scene.lights.count", "required"}));
  EXPECT_TRUE(ThrowsInputError([&] { r.String("pattern"); }, {"scene.lights.pattern", "required"}));
  EXPECT_TRUE(ThrowsInputError([&] { r.Raw("x"); }, {"scene.lights.x"}));
}

TEST(ObjectReader, WrongTypesNameThePath) {
  const Json j = ParseJson(R"({"n": "1", "i": 1.5, "b": 1, "s": 3, "v": [1, 2], "w": [1, "2", 3],
                               "a": [1, 2, null], "o": {"x": 1}, "t": true, "big": 4294967297,
                               "neg": -4294967297})",
                           "t");
  ObjectReader r(j, "p");
  EXPECT_TRUE(ThrowsInputError([&] { r.Number("n"); }, {"p.n", "expected a number"}));
  EXPECT_TRUE(ThrowsInputError([&] { r.Number("t"); }, {"p.t", "expected a number"}));
  EXPECT_TRUE(ThrowsInputError([&] { r.Number("o"); }, {"p.o"}));
  EXPECT_TRUE(ThrowsInputError([&] { r.Int("i"); }, {"p.i", "expected an integer"}));
  EXPECT_TRUE(ThrowsInputError([&] { r.Int("n"); }, {"p.n", "integer"}));
  EXPECT_TRUE(ThrowsInputError([&] { r.Int("big"); }, {"p.big"}));  // must not wrap to 1
  EXPECT_TRUE(ThrowsInputError([&] { r.Int("neg"); }, {"p.neg"}));
  EXPECT_TRUE(ThrowsInputError([&] { r.Bool("b", false); }, {"p.b", "true or false"}));
  EXPECT_TRUE(ThrowsInputError([&] { r.String("s"); }, {"p.s", "expected a string"}));
  EXPECT_TRUE(ThrowsInputError([&] { r.Vec3("v"); }, {"p.v", "3 numbers"}));
  EXPECT_TRUE(ThrowsInputError([&] { r.Vec3("w"); }, {"p.w[1]", "expected a number"}));
  EXPECT_TRUE(ThrowsInputError([&] { r.Numbers("a"); }, {"p.a[2]"}));
  EXPECT_TRUE(ThrowsInputError([&] { r.Numbers("n"); }, {"p.n", "array"}));
}

TEST(ObjectReader, FinishListsEveryUnreadKeyByPath) {
  const Json j = ParseJson(R"({"cast_shadows": {}, "noise": {}, "blur": 1})", "t");
  ObjectReader r(j, "scene.effects");
  r.Raw("cast_shadows");
  EXPECT_TRUE(r.Has("noise"));  // Has does not count as reading
  EXPECT_TRUE(ThrowsInputError([&] { r.Finish(); }, {"unknown key", "scene.effects.noise", "scene.effects.blur"}));
  try {
    r.Finish();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).find("scene.effects.cast_shadows"), std::string::npos) << e.what();
  }
  r.Raw("noise");
  r.Raw("blur");
  EXPECT_NO_THROW(r.Finish());
}

TEST(AsNumberAndAsVec3, FiniteNumbersOnly) {
  EXPECT_EQ(AsNumber(Json(1.25), "x"), 1.25);
  EXPECT_TRUE(ThrowsInputError([] { AsNumber(Json("1"), "x.y"); }, {"x.y"}));
  EXPECT_TRUE(ThrowsInputError([] { AsNumber(Json(), "x.y"); }, {"x.y"}));
  // A Json built in code (not parsed) can hold NaN or infinity.
  EXPECT_TRUE(ThrowsInputError([] { AsNumber(Json(std::numeric_limits<double>::quiet_NaN()), "x.nan"); },
                               {"x.nan", "finite"}));
  EXPECT_TRUE(ThrowsInputError([] { AsNumber(Json(std::numeric_limits<double>::infinity()), "x.inf"); },
                               {"x.inf", "finite"}));
  EXPECT_EQ(AsVec3(Json{1, 2, 3}, "v"), Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(ThrowsInputError([] { AsVec3(Json{1, 2, 3, 4}, "v"); }, {"v"}));
  EXPECT_TRUE(ThrowsInputError([] { AsVec3(Json{{"x", 1}}, "v"); }, {"v"}));
}

TEST(Utf8, WellFormedSequencesOnly) {
  EXPECT_TRUE(IsValidUtf8(""));
  EXPECT_TRUE(IsValidUtf8("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80 \xf4\x8f\xbf\xbf"));  // é € 😀 U+10FFFF
  for (const char* bad : {"\xff", "caf\xe9", "\xc0\xaf", "\xc1\xbf", "\xe0\x80\xaf", "\xed\xa0\x80",
                          "\xf0\x80\x80\xaf", "\xf4\x90\x80\x80", "\xf5\x80\x80\x80", "\xe2\x82", "\x80"})
    EXPECT_FALSE(IsValidUtf8(bad)) << EscapeForMessage(bad);
}

TEST(Utf8, EscapeForMessageKeepsTextAndEscapesBytes) {
  EXPECT_EQ(EscapeForMessage("caf\xc3\xa9"), "caf\xc3\xa9");
  EXPECT_EQ(EscapeForMessage("caf\xe9!"), "caf\\xE9!");
  EXPECT_EQ(EscapeForMessage("a\nb\x7f"), "a\\x0Ab\\x7F");
  EXPECT_EQ(EscapeForMessage("\xed\xa0\x80"), "\\xED\\xA0\\x80");
  EXPECT_EQ(EscapeForMessage(std::string("a\0b", 3)), "a\\x00b");
  // Cut at max_bytes, never inside a sequence.
  EXPECT_EQ(EscapeForMessage("abcdef", 3), "abc...");
  EXPECT_EQ(EscapeForMessage("ab\xc3\xa9", 3), "ab...");
  EXPECT_EQ(Quoted("x\xff"), "\"x\\xFF\"");
  for (const char* s : {"\xff\xfe", "caf\xe9", "\xe2\x82"}) EXPECT_TRUE(IsValidUtf8(EscapeForMessage(s)));
}

TEST(ParseJson, MalformedUtf8IsMalformedJsonWithAnEscapedMessage) {
  try {
    ParseJson("{\"name\": \"caf\xe9\"}", "request");
    ADD_FAILURE() << "no exception";
  } catch (const CodedInputError& e) {
    EXPECT_EQ(e.code(), "malformed_json");
    const std::string m = e.what();
    EXPECT_TRUE(IsValidUtf8(m)) << m;
    EXPECT_EQ(m.rfind("request: malformed JSON at byte 15: ", 0), 0u) << m;
    EXPECT_NE(m.find("\\xE9"), std::string::npos) << m;
    EXPECT_EQ(m.find("[json.exception"), std::string::npos) << m;
    // The error answer built from it serialises.
    EXPECT_NO_THROW((Json{{"message", m}}.dump()));
  }
  EXPECT_THROW(ParseJson("{\"\\ud800\": 1}", "request"), CodedInputError);
  EXPECT_THROW(ParseJson("[1e999]", "request"), CodedInputError);
}

TEST(DumpJson, ReplacesInvalidUtf8InsteadOfThrowing) {
  const Json j{{"message", std::string("bad \xff byte")}};
  EXPECT_THROW(j.dump(), Json::type_error);
  EXPECT_EQ(DumpJson(j), "{\"message\":\"bad \xef\xbf\xbd byte\"}");
  EXPECT_TRUE(IsValidUtf8(DumpJson(j, 2)));
}

}  // namespace
}  // namespace glint::proto
