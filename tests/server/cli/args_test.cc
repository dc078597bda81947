// Tests of server/cli/args.h: valued flags, switches and positional words; unknown
// flags, missing values, repeated flags and stray words are InputErrors naming them.
#include "server/cli/args.h"

#include <gtest/gtest.h>

#include "core/util/error.h"

namespace glint::cli {
namespace {

const std::set<std::string> kValued = {"mesh", "out", "cycles", "scale"};
const std::set<std::string> kSwitches = {"incremental", "no-shadows"};

// The InputError message of constructing Args, or "" when it succeeds.
std::string ParseError(const std::vector<std::string>& argv, int positional = 0) {
  try {
    Args a(argv, kValued, kSwitches, positional);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Args, ValuesSwitchesAndPositionals) {
  const Args a({"scene.json", "--mesh", "m.ply", "--incremental", "--out", "--weird-but-a-value"}, kValued, kSwitches, 1);
  EXPECT_TRUE(a.Has("mesh"));
  EXPECT_EQ(a.Get("mesh"), "m.ply");
  EXPECT_EQ(a.Get("out"), "--weird-but-a-value");  // a valued flag takes the next word as it is
  EXPECT_TRUE(a.Has("incremental"));
  EXPECT_FALSE(a.Has("no-shadows"));
  EXPECT_FALSE(a.Has("cycles"));
  ASSERT_EQ(a.Positional().size(), 1u);
  EXPECT_EQ(a.Positional()[0], "scene.json");
  EXPECT_EQ(a.Get("cycles", "7"), "7");
  EXPECT_EQ(a.Get("mesh", "fallback"), "m.ply");
}

TEST(Args, EmptyArgvAndRepeatedSwitch) {
  const Args a({}, kValued, kSwitches);
  EXPECT_FALSE(a.Has("mesh"));
  EXPECT_TRUE(a.Positional().empty());
  const Args b({"--incremental", "--incremental"}, kValued, kSwitches);
  EXPECT_TRUE(b.Has("incremental"));
}

TEST(Args, RequiredFlagMissing) {
  const Args a({"--mesh", "m.ply"}, kValued, kSwitches);
  try {
    a.Get("out");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--out is required"), std::string::npos) << e.what();
  }
}

TEST(Args, UnknownFlag) {
  const std::string msg = ParseError({"--mesh", "m.ply", "--colour", "red"});
  EXPECT_NE(msg.find("unknown option --colour"), std::string::npos) << msg;
  // A switch name is not accepted with a single dash or as a value-taking flag's name.
  EXPECT_NE(ParseError({"-mesh", "m.ply"}).find("unexpected argument '-mesh'"), std::string::npos);
}

TEST(Args, MissingValue) {
  const std::string msg = ParseError({"--incremental", "--mesh"});
  EXPECT_NE(msg.find("--mesh needs a value"), std::string::npos) << msg;
}

TEST(Args, RepeatedValuedFlag) {
  const std::string msg = ParseError({"--out", "a.ply", "--out", "b.ply"});
  EXPECT_NE(msg.find("--out given twice"), std::string::npos) << msg;
}

TEST(Args, StrayWords) {
  std::string msg = ParseError({"--mesh", "m.ply", "extra"});
  EXPECT_NE(msg.find("unexpected argument 'extra'"), std::string::npos) << msg;
  msg = ParseError({"a.json", "b.json"}, 1);
  EXPECT_NE(msg.find("unexpected argument 'b.json'"), std::string::npos) << msg;
  EXPECT_EQ(ParseError({"a.json", "b.json"}, 2), "");
}

TEST(Args, Numbers) {
  const Args a({"--cycles", "12", "--scale", "0.25"}, kValued, kSwitches);
  EXPECT_EQ(a.GetInt("cycles", 1), 12);
  EXPECT_EQ(a.GetDouble("scale", 1), 0.25);
  EXPECT_EQ(a.GetInt("mesh", 5), 5);  // absent: the fallback
  EXPECT_EQ(a.GetDouble("out", 2.5), 2.5);
  for (const char* bad : {"12x", "", "1.5", "ten", "99999999999999"}) {
    const Args b({"--cycles", bad}, kValued, kSwitches);
    try {
      b.GetInt("cycles", 1);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--cycles: expected an integer"), std::string::npos) << e.what();
    }
  }
  for (const char* bad : {"0.5.5", "", "abc", "1e"}) {
    const Args b({"--scale", bad}, kValued, kSwitches);
    EXPECT_THROW(b.GetDouble("scale", 1), InputError) << bad;
  }
}

}  // namespace
}  // namespace glint::cli
