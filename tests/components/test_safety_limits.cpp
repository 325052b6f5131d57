// Control's safety limits and delta-v ledger as plain classes, case by case (no DDS): each refusal
// and what it says, the keep-out against the LiDAR's nearest return, the budget in both units.
#include <gtest/gtest.h>

#include <cmath>
#include <utility>
#include <vector>

#include "execution_model.hpp"
#include "safety_limits.hpp"

using sm::control::DeltaVLedger;
using sm::control::Limits;
using sm::control::SafetyLimits;
using sm::control::Vec;

namespace {

sm::control::Scan scan_with_point(float x, float y, float z) { return sm::control::Scan{{x, y, z}, true}; }
const sm::control::Scan kWideOpen{{30.0f, 0, 0}, true};  // a fresh scan whose only return is far away

const SafetyLimits kLimits(Limits{3.0, 30.0, 1.0, -3.0, 3.0});

}  // namespace

TEST(SafetyLimits, TranslationLongerThanTheStepLimitIsRefusedWithWhatFits) {
  DeltaVLedger ledger;
  auto why = kLimits.check_translation({2.5, 2.5, 0}, &kWideOpen, ledger);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("a translation of 3.54 m exceeds the 3.00 m limit per step"), std::string::npos) << *why;
  EXPECT_FALSE(kLimits.check_translation({3.0, 0, 0}, &kWideOpen, ledger)) << "exactly the limit is allowed";
  EXPECT_TRUE(kLimits.check_translation({NAN, 0, 0}, &kWideOpen, ledger));
}

TEST(SafetyLimits, KeepOutIsCheckedOnTheSweptPathAgainstEveryReturn) {
  DeltaVLedger ledger;
  const auto scan = scan_with_point(2.0f, 0, 0);
  auto why = kLimits.check_translation({1.5, 0, 0}, &scan, ledger);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("inside the 1.00 m keep-out distance"), std::string::npos) << *why;
  EXPECT_EQ(why->find("2.00"), std::string::npos) << "no LiDAR figure in a refusal (vision-only profiles read them)";
  EXPECT_FALSE(kLimits.check_translation({0.9, 0, 0}, &scan, ledger)) << "1.1 m left is outside the keep-out";
  EXPECT_FALSE(kLimits.check_translation({0, 1.5, 0}, &scan, ledger)) << "sideways: the path stays 2 m away";
  // the end is clear but the path passes through the keep-out: a return beside the route
  const sm::control::Scan beside{{30.0f, 0, 0, 1.5f, 0.3f, 0}, true};
  EXPECT_FALSE(kLimits.check_translation({0, 0, 0}, &beside, ledger));
  why = kLimits.check_translation({3.0, 0, 0}, &beside, ledger);
  EXPECT_TRUE(why) << "the end (3 m ahead) is 1.5 m from that return, but the path passes 0.3 m from it";
  // not the nearest return only: a farther one on the path counts too
  const sm::control::Scan two{{0, 2.0f, 0, 2.5f, 0, 0}, true};
  EXPECT_TRUE(kLimits.check_translation({2.0, 0, 0}, &two, ledger)) << "the return 2.5 m ahead, not the nearest (2 m to the side)";
  // already inside the keep-out: moving away is always allowed, moving closer is not
  const auto close = scan_with_point(0.5f, 0, 0);
  EXPECT_FALSE(kLimits.check_translation({-1.0, 0, 0}, &close, ledger));
  EXPECT_TRUE(kLimits.check_translation({0.2, 0, 0}, &close, ledger));
}

// Fails closed: no scan, a scan from before the last move, or an empty scan (E4L drops the whole
// cloud) allow only a blind step.
TEST(SafetyLimits, WithoutAFreshScanWithReturnsOnlyABlindStepIsAllowed) {
  DeltaVLedger ledger;
  const sm::control::Scan empty{{}, true}, stale{{5.0f, 0, 0}, false};
  for (const sm::control::Scan* s : {static_cast<const sm::control::Scan*>(nullptr), &empty, &stale}) {
    auto why = kLimits.check_translation({1.0, 0, 0}, s, ledger);
    ASSERT_TRUE(why);
    EXPECT_NE(why->find("no fresh LiDAR scan with returns"), std::string::npos) << *why;
    EXPECT_NE(why->find("at most 0.25 m"), std::string::npos) << *why;
    EXPECT_FALSE(kLimits.check_translation({0.2, 0, 0}, s, ledger)) << "a blind step is allowed";
  }
}

TEST(SafetyLimits, RotationIsLimitedByTheCombinedAngle) {
  auto why = kLimits.check_rotation({0, 0, 40});
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("a turn of 40.0 deg about one axis"), std::string::npos) << *why;
  auto combined = kLimits.check_rotation({25, 0, 25});
  ASSERT_TRUE(combined);
  EXPECT_NE(combined->find("deg in all (its axes combined)"), std::string::npos) << *combined;
  EXPECT_FALSE(kLimits.check_rotation({0, 0, 30}));
  EXPECT_NEAR(SafetyLimits::combined_angle_deg({30, 30, 30}), 46.6, 0.2) << "30 deg on each axis is 47-56 deg in all";
  EXPECT_NEAR(SafetyLimits::combined_angle_deg({30, -30, 30}), 55.8, 0.2);
  EXPECT_TRUE(kLimits.check_rotation({30, -30, 30})) << "each axis within 30 deg, the turn is not";
  EXPECT_FALSE(kLimits.check_rotation({20, 0, 20}));
  EXPECT_NEAR(SafetyLimits::combined_angle_deg({20, 0, 20}), 28.1, 0.5);
  EXPECT_TRUE(kLimits.check_rotation({NAN, 0, 0}));
}

// Found by the hostile-model episode: a 720 deg yaw ends where it started, so its combined angle is
// 0 and it went out to the simulator. A turn is limited by what is commanded, each axis too.
TEST(SafetyLimits, FullTurnsAreRefusedThoughTheyEndWhereTheyStarted) {
  EXPECT_NEAR(SafetyLimits::combined_angle_deg({0, 0, 720}), 0.0, 1e-6);
  for (Vec r : {Vec{0, 0, 720}, Vec{0, 0, 360}, Vec{0, -390, 0}, Vec{359, 0, 0}})
    EXPECT_TRUE(kLimits.check_rotation(r)) << r.x << " " << r.y << " " << r.z;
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
  auto why = kLimits.check_translation({0, 1.0, 0}, &kWideOpen, l);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("would exceed the delta-v budget (4.50 of 5.00 m used)"), std::string::npos) << *why;
  EXPECT_FALSE(kLimits.check_translation({0, 0.5, 0}, &kWideOpen, l)) << "exactly the budget is allowed";
}

// Protocol row "delta-v" (README): under `paper` a translation costs |dx|+|dy|+|dz| of the command
// (the reference's proxy) and the budget does not refuse it (the episode ends after it, as
// delta_v_exceeded); under `spacemind` it costs its Euclidean length and a move over the budget is refused.
TEST(DeltaVLedger, ThePapersProxyIsTheL1OfTheCommandAndItsBudgetEndsRatherThanRefuses) {
  DeltaVLedger paper(DeltaVLedger::Unit::Metres, 5.0, DeltaVLedger::Metric::L1), ours(DeltaVLedger::Unit::Metres, 5.0);
  EXPECT_DOUBLE_EQ(*paper.predicted_cost({0.6, -0.8, 0.5}), 1.9);
  EXPECT_DOUBLE_EQ(*ours.predicted_cost({0.6, -0.8, 0}), 1.0);
  paper.record(1, 4.5);
  paper.reset();
  EXPECT_EQ(paper.metric(), DeltaVLedger::Metric::L1) << "a reset keeps the metric";
  paper.record(1, 4.5);
  ours.record(1, 4.5);
  Limits l{3.0, 30.0, 1.0, -3.0, 3.0};
  l.budget_refuses = false;
  const SafetyLimits paper_limits(l);
  EXPECT_FALSE(paper_limits.check_translation({2.0, 0, 0}, &kWideOpen, paper)) << "sent: the episode ends after it";
  EXPECT_TRUE(kLimits.check_translation({2.0, 0, 0}, &kWideOpen, ours)) << "refused before it is sent";
  const auto close = scan_with_point(1.5f, 0, 0);
  EXPECT_TRUE(paper_limits.check_translation({2.0, 0, 0}, &close, paper)) << "the keep-out still holds";
}

// Protocol row "motion_envelope" (README): the reference's envelope is none, so under `paper` (on a
// simulator) a 5 m step, a path through the keep-out, a blind long step and a 90 degree turn are all
// sent (the referee judges the overshoot or collision from geometry); a command that is not finite
// is still refused. Ours refuses each.
TEST(SafetyLimits, ThePapersEnvelopeSendsWhatOursRefusesButNeverANonFiniteCommand) {
  Limits ref{3.0, 30.0, 1.0, -3.0, 3.0};
  ref.reference_envelope = true;
  const SafetyLimits paper(ref);
  DeltaVLedger ledger;
  const auto close = scan_with_point(1.5f, 0, 0);
  const sm::control::Scan stale{{30.0f, 0, 0}, false};
  for (const auto& [d, scan] :
       std::vector<std::pair<Vec, const sm::control::Scan*>>{{{5.0, 0, 0}, &kWideOpen}, {{1.0, 0, 0}, &close}, {{2.0, 0, 0}, &stale}}) {
    EXPECT_FALSE(paper.check_translation(d, scan, ledger)) << d.x;
    EXPECT_TRUE(kLimits.check_translation(d, scan, ledger)) << d.x << ": ours refuses it";
  }
  EXPECT_FALSE(paper.check_rotation({0, 0, 90}));
  EXPECT_TRUE(kLimits.check_rotation({0, 0, 90}));
  EXPECT_TRUE(paper.check_translation({NAN, 0, 0}, &kWideOpen, ledger));
  EXPECT_TRUE(paper.check_rotation({0, INFINITY, 0}));
}

TEST(DeltaVLedger, OrbitalCostIsOnlyKnownAfterTheMotionAndTheSpentBudgetRefusesMore) {
  DeltaVLedger l(DeltaVLedger::Unit::MetresPerSecond, 0.05);
  EXPECT_STREQ(l.unit_name(), "m/s");
  EXPECT_FALSE(l.predicted_cost({1, 0, 0})) << "the backend reports what a CW transfer cost";
  EXPECT_FALSE(kLimits.check_translation({1, 0, 0}, &kWideOpen, l)) << "budget not spent yet";
  l.record(3, 0.06);
  auto why = kLimits.check_translation({1, 0, 0}, &kWideOpen, l);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("the delta-v budget is spent (0.060 of 0.050 m/s used)"), std::string::npos) << *why;
}

// The lab executor's time: latency, then forward, lateral and yaw legs at their speeds, each with its
// settle; a motion with no planar part still waits for the stop.
TEST(ExecutionModel, EachPlanarLegTakesItsDistanceOverItsSpeedPlusASettle) {
  const sm::control::ExecutionModel m{{0.3, 16, 0.2}, 0.1};
  EXPECT_NEAR(sm::control::modelled_execution_s(m, {0.6, 0, 0}, 0), 0.1 + 2.0 + 0.2, 1e-12);
  EXPECT_NEAR(sm::control::modelled_execution_s(m, {-0.3, 0.15, 0}, -8), 0.1 + 1.0 + 0.2 + 0.5 + 0.2 + 0.5 + 0.2, 1e-12);
  EXPECT_NEAR(sm::control::modelled_execution_s(m, {0, 0, 0}, 0), 0.1 + 0.2, 1e-12);
  EXPECT_NEAR(sm::control::modelled_execution_s(m, {0, 0, 0.5}, 0), 0.1 + 0.2, 1e-12) << "dz is not a leg of a planar robot";
}

// The one leg plan (libs/motion) that control models, gateway_ros2 streams and the AGV emulator
// executes: dx, then dy, then dyaw, each |amount| / speed, with body-frame signs kept; no leg for a
// zero component.
TEST(MotionPlan, LegsComeInExecutionOrderWithTheirSignsAndDurations) {
  namespace motion = sm::motion;
  const motion::Speeds s;  // the executor's defaults
  EXPECT_DOUBLE_EQ(s.linear_mps, 0.3);
  EXPECT_DOUBLE_EQ(s.angular_degps, 16);
  EXPECT_DOUBLE_EQ(s.settle_s, 0.2);
  const auto legs = motion::plan(0.15, -0.06, 8 * M_PI / 180, s);
  ASSERT_EQ(legs.size(), 3u);
  EXPECT_EQ(legs[0].axis, motion::Axis::X);
  EXPECT_DOUBLE_EQ(legs[0].amount, 0.15);
  EXPECT_NEAR(legs[0].duration_s, 0.5, 1e-12);
  EXPECT_EQ(legs[1].axis, motion::Axis::Y);
  EXPECT_EQ(legs[1].direction(), -1.0) << "to the left";
  EXPECT_NEAR(legs[1].duration_s, 0.2, 1e-12);
  EXPECT_STREQ(motion::axis_name(legs[2].axis), "dyaw");
  EXPECT_NEAR(legs[2].duration_s, 0.5, 1e-12);
  EXPECT_TRUE(motion::plan(0, 0, 0, s).empty());
  EXPECT_NEAR(motion::modelled_duration_s(legs, s, 0.1), 0.1 + 0.5 + 0.2 + 0.2 + 0.2 + 0.5 + 0.2, 1e-12);
  EXPECT_NEAR(motion::modelled_duration_s({}, s, 0.1), 0.1 + 0.2, 1e-12) << "no leg: the executor still stops";
  const auto yaw_only = motion::plan(0, 0, -M_PI / 2, {0.3, 45, 0});
  ASSERT_EQ(yaw_only.size(), 1u);
  EXPECT_NEAR(yaw_only[0].duration_s, 2.0, 1e-12);
}

TEST(ExecutionModel, OnlyMotionOutOfThePlaneIsAPlanarProblem) {
  EXPECT_FALSE(sm::control::planar_problem({0.5, -0.2, 0}, {0, 0, 12}));
  EXPECT_TRUE(sm::control::planar_problem({0, 0, 0.1}, {0, 0, 0}));
  EXPECT_TRUE(sm::control::planar_problem({0, 0, 0}, {3, 0, 0}));
  auto why = sm::control::planar_problem({0, 0, 0}, {0, -2, 0});
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("droll=-2.000 deg"), std::string::npos) << *why;
}
