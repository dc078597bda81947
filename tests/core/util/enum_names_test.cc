// The one name table per enum: the generic lookups, and every table beside its enum
// names each value once and parses back to it.
#include "core/util/enum_names.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "core/fit/fit_backend.h"
#include "core/fit/vertex_model.h"
#include "core/photo/photo.h"
#include "core/plan/next_light.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

enum class Fruit { kApple, kPear, kPlum };
constexpr EnumName<Fruit> kFruitNames[] = {{Fruit::kApple, "apple"}, {Fruit::kPear, "pear"}, {Fruit::kPlum, "plum"}};

TEST(EnumNames, NameAndValueOfEachEntry) {
  EXPECT_STREQ(NameOf(kFruitNames, Fruit::kPear), "pear");
  EXPECT_STREQ(NameOf(kFruitNames, static_cast<Fruit>(7)), "unknown");
  EXPECT_EQ(ValueOf(kFruitNames, "plum"), Fruit::kPlum);
  EXPECT_EQ(ValueOf(kFruitNames, "Plum"), std::nullopt);
  EXPECT_EQ(ValueOf(kFruitNames, ""), std::nullopt);
}

TEST(EnumNames, ListsTheValidNames) {
  EXPECT_EQ(NamesOf(kFruitNames), "apple, pear or plum");
  EXPECT_EQ(NamesOf(kFruitNames, {Fruit::kPlum, Fruit::kApple}), "apple or plum");
  EXPECT_EQ(NamesOf(kFruitNames, {Fruit::kPear}), "pear");
}

TEST(EnumNames, ParseEnumAcceptsTheNamesAndRefusesOthersListingTheValidOnes) {
  EXPECT_EQ(ParseEnum(kFruitNames, "apple", "--fruit"), Fruit::kApple);
  EXPECT_EQ(testing::InputErrorOf([] { ParseEnum(kFruitNames, "kiwi", "--fruit"); }),
            "--fruit must be apple, pear or plum (got 'kiwi')");
  // A subset: a valid name outside it is refused, and only the subset is listed.
  EXPECT_EQ(ParseEnum(kFruitNames, "plum", "fruit", {Fruit::kPear, Fruit::kPlum}), Fruit::kPlum);
  EXPECT_EQ(testing::InputErrorOf([] { ParseEnum(kFruitNames, "apple", "fruit", {Fruit::kPear, Fruit::kPlum}); }),
            "fruit must be pear or plum (got 'apple')");
}

template <typename E, std::size_t N>
void ExpectNamesEachValueOnce(const EnumName<E> (&table)[N], std::initializer_list<E> values) {
  EXPECT_EQ(N, values.size()) << "a value without a name, or a name without a value";
  std::set<std::string> names;
  for (const E v : values) {
    const std::string name = NameOf(table, v);
    EXPECT_NE(name, "unknown");
    EXPECT_TRUE(names.insert(name).second) << "two values named " << name;
    EXPECT_EQ(ValueOf(table, name), v) << name;
  }
}

TEST(EnumNames, EveryTableNamesEachValueOnce) {
  ExpectNamesEachValueOnce(kBackendNames, {Backend::kCpu, Backend::kGl, Backend::kAuto, Backend::kCpuSimd});
  ExpectNamesEachValueOnce(kPhotoEncodingNames, {PhotoEncoding::kAuto, PhotoEncoding::kLinear, PhotoEncoding::kSrgb});
  ExpectNamesEachValueOnce(kFitMethodNames, {FitMethod::kSeed, FitMethod::kRobust});
  ExpectNamesEachValueOnce(kRobustLossNames, {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy});
  ExpectNamesEachValueOnce(kPlannerMethodNames, {PlannerMethod::kSeedBins, PlannerMethod::kUncertainty});
}

// The spellings are the ones files, flags and the API have always used.
TEST(EnumNames, TheSpellingsInUse) {
  EXPECT_EQ(NamesOf(kBackendNames), "cpu, cpu-simd, gl or auto");
  EXPECT_EQ(NamesOf(kPhotoEncodingNames), "auto, linear or srgb");
  EXPECT_EQ(NamesOf(kFitMethodNames), "seed or robust");
  EXPECT_EQ(NamesOf(kRobustLossNames), "cauchy, huber or none");
  EXPECT_EQ(NamesOf(kPlannerMethodNames), "uncertainty or seed-bins");
  EXPECT_EQ(ParseBackend("cpu-simd"), Backend::kCpuSimd);
  EXPECT_EQ(ParsePhotoEncoding("srgb"), PhotoEncoding::kSrgb);
  EXPECT_EQ(ParseFitMethod("seed"), FitMethod::kSeed);
  EXPECT_EQ(ParseRobustLoss("huber"), RobustLoss::kHuber);
  EXPECT_EQ(ParsePlannerMethod("seed-bins"), PlannerMethod::kSeedBins);
  EXPECT_STREQ(BackendName(Backend::kGl), "gl");
  EXPECT_STREQ(PhotoEncodingName(PhotoEncoding::kLinear), "linear");
  EXPECT_STREQ(FitMethodName(FitMethod::kRobust), "robust");
  EXPECT_STREQ(RobustLossName(RobustLoss::kCauchy), "cauchy");
  EXPECT_STREQ(PlannerMethodName(PlannerMethod::kUncertainty), "uncertainty");
}

}  // namespace
}  // namespace glint
