// Control's safety limits and delta-v ledger as plain classes, case by case (no DDS): each refusal
// and what it says, the keep-out against the LiDAR's nearest return, the budget in both units.
#include <gtest/gtest.h>

#include "safety_limits.hpp"

using sm::control::DeltaVLedger;
using sm::control::Limits;
using sm::control::SafetyLimits;
using sm::control::Vec;

namespace {

sm::lidar::Summary scan_with_point(float x, float y, float z) { return sm::lidar::summarize(std::vector<float>{x, y, z}); }

const SafetyLimits kLimits(Limits{3.0, 30.0, 1.0, -3.0, 3.0});

}  // namespace

TEST(SafetyLimits, TranslationLongerThanTheStepLimitIsRefusedWithWhatFits) {
  DeltaVLedger ledger;
  auto why = kLimits.check_translation({2.5, 2.5, 0}, std::nullopt, ledger);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("a translation of 3.54 m exceeds the 3.00 m limit per step"), std::string::npos) << *why;
  EXPECT_FALSE(kLimits.check_translation({3.0, 0, 0}, std::nullopt, ledger)) << "exactly the limit is allowed";
}

TEST(SafetyLimits, KeepOutIsMeasuredFromTheNewCameraPositionToTheNearestReturn) {
  DeltaVLedger ledger;
  const auto scan = scan_with_point(2.0f, 0, 0);
  auto why = kLimits.check_translation({1.5, 0, 0}, scan, ledger);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("would leave 0.50 m to the nearest surface (LiDAR now 2.00 m), inside the 1.00 m keep-out"), std::string::npos) << *why;
  EXPECT_FALSE(kLimits.check_translation({0.9, 0, 0}, scan, ledger)) << "1.1 m left is outside the keep-out";
  EXPECT_FALSE(kLimits.check_translation({0, 1.5, 0}, scan, ledger)) << "sideways: 2.5 m from the point";
  // Already inside the keep-out: moving away is always allowed, moving closer is not.
  const auto close = scan_with_point(0.5f, 0, 0);
  EXPECT_FALSE(kLimits.check_translation({-1.0, 0, 0}, close, ledger));
  EXPECT_TRUE(kLimits.check_translation({0.2, 0, 0}, close, ledger));
}

TEST(SafetyLimits, RotationIsLimitedPerAxis) {
  auto why = kLimits.check_rotation({0, 0, 40});
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("a rotation of 40.0 deg exceeds the 30.0 deg limit"), std::string::npos) << *why;
  EXPECT_TRUE(kLimits.check_rotation({-31, 0, 0}));
  EXPECT_FALSE(kLimits.check_rotation({30, -30, 30}));
}

TEST(SafetyLimits, ExposureOutsideTheRangeIsRefused) {
  EXPECT_FALSE(kLimits.check_exposure(-3.0));
  EXPECT_FALSE(kLimits.check_exposure(2.5));
  auto why = kLimits.check_exposure(5);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("outside -3.0..3.0 EV"), std::string::npos) << *why;
}

TEST(DeltaVLedger, KinematicCostIsTheEuclideanLengthOfEachTranslation) {
  DeltaVLedger l(DeltaVLedger::Unit::Metres, 0);
  EXPECT_STREQ(l.unit_name(), "m");
  ASSERT_TRUE(l.predicted_cost({0.6, 0.8, 0}));
  EXPECT_DOUBLE_EQ(*l.predicted_cost({0.6, 0.8, 0}), 1.0) << "Euclidean, not |dx|+|dy|+|dz| = 1.4";
  l.record(7, *l.predicted_cost({0.6, 0.8, 0}));
  l.record(8, *l.predicted_cost({0, 0, -2}));
  EXPECT_DOUBLE_EQ(l.used(), 3.0);
  EXPECT_EQ(l.motions(), 2u);
  EXPECT_EQ(l.last_command_id(), 8u);
  EXPECT_DOUBLE_EQ(l.last_step(), 2.0);
  l.reset();
  EXPECT_DOUBLE_EQ(l.used(), 0.0);
  EXPECT_EQ(l.motions(), 0u);
}

TEST(DeltaVLedger, KinematicBudgetRefusesTheMoveThatWouldExceedIt) {
  DeltaVLedger l(DeltaVLedger::Unit::Metres, 5.0);
  l.record(1, 2.5);
  l.record(2, 2.0);
  auto why = kLimits.check_translation({0, 1.0, 0}, std::nullopt, l);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("would exceed the delta-v budget (4.50 of 5.00 m used)"), std::string::npos) << *why;
  EXPECT_FALSE(kLimits.check_translation({0, 0.5, 0}, std::nullopt, l)) << "exactly the budget is allowed";
}

TEST(DeltaVLedger, OrbitalCostIsOnlyKnownAfterTheMotionAndTheSpentBudgetRefusesMore) {
  DeltaVLedger l(DeltaVLedger::Unit::MetresPerSecond, 0.05);
  EXPECT_STREQ(l.unit_name(), "m/s");
  EXPECT_FALSE(l.predicted_cost({1, 0, 0})) << "the backend reports what a CW transfer cost";
  EXPECT_FALSE(kLimits.check_translation({1, 0, 0}, std::nullopt, l)) << "budget not spent yet";
  l.record(3, 0.06);
  auto why = kLimits.check_translation({1, 0, 0}, std::nullopt, l);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("the delta-v budget is spent (0.060 of 0.050 m/s used)"), std::string::npos) << *why;
}
