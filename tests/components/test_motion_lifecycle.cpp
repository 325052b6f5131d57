// Control's motion lifecycle (components/control/src/motion_lifecycle.hpp) driven synchronously,
// in the F Prime tester's style: an input goes in with its time, and the outputs (what was
// published, the approval records, the stop, the ledger, events, counters, the tool's reply) are
// recorded in order and checked. Every path: approve, deny, approval timeout, observe (by stamp and
// timed), the half-way resend, the observation timeout, the e-stop while waiting and mid-motion,
// its reset, the orbital ledger's propulsion report, a new episode. No DDS, no threads, no sleeps.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "motion_lifecycle.hpp"

using namespace std::chrono_literals;
using sm::control::Clock;
using sm::control::DeltaVLedger;
using sm::control::Level;
using sm::control::LifecycleConfig;
using sm::control::Motion;
using sm::control::MotionLifecycle;
using sm::tools::ToolResult;

namespace {

// Records every output as one line.
struct Recorder : sm::control::MotionEffects {
  std::vector<std::string> out;
  std::uint64_t next_stamp = 1000;
  std::string publish_error;  // non-empty: the next publish fails with it
  bool republish_ok = true;

  std::variant<std::uint64_t, std::string> publish(const Motion& m) override {
    if (!publish_error.empty()) {
      out.push_back("publish-failed " + std::to_string(m.id));
      return publish_error;
    }
    out.push_back("publish " + std::to_string(m.id));
    return next_stamp;
  }
  bool republish(const Motion& m) override {
    out.push_back("republish " + std::to_string(m.id));
    return republish_ok;
  }
  void approval(const Motion& m, const std::string& state, const std::string& by, const std::string& reason) override {
    out.push_back("approval " + std::to_string(m.id) + " " + state + (by.empty() ? "" : " by " + by) +
                  (reason.empty() ? "" : ": " + reason));
  }
  void stop(bool engaged, std::uint32_t engagements, std::uint64_t cancelled, const std::string&) override {
    out.push_back(std::string(engaged ? "stop engaged" : "stop released") + " #" + std::to_string(engagements) + " cancelled " +
                  std::to_string(cancelled));
  }
  void ledger(const DeltaVLedger& l) override {
    char b[64];
    std::snprintf(b, sizeof b, "ledger %.2f %s", l.used(), l.unit_name());
    out.push_back(b);
  }
  void event(Level level, const std::string& name, const std::string&) override {
    out.push_back(std::string("event ") + (level == Level::Error ? "E " : level == Level::Warning ? "W " : "I ") + name);
  }
  void count(const std::string& c) override { out.push_back("count " + c); }
  std::vector<std::string> take() { return std::exchange(out, {}); }
};

struct Replies {
  std::vector<ToolResult> got;
  sm::control::MotionReply sink() {
    return [this](ToolResult r) { got.push_back(std::move(r)); };
  }
  std::string text(std::size_t i) const { return got.at(i).content.at(0).at("text").get<std::string>(); }
};

Motion forward(std::uint64_t id, double dx = 0.6) {
  Motion m;
  m.id = id;
  m.d = {dx, 0, 0};
  m.text = "Position change sent: dx=" + std::to_string(dx);
  return m;
}

using Lines = std::vector<std::string>;

class Lifecycle : public ::testing::Test {
 protected:
  LifecycleConfig cfg(bool timed = false, sm::control::Approval a = sm::control::Approval::None) {
    LifecycleConfig c;
    c.timed = timed;
    c.model = {{0.3, 16, 0.2}, 0.1};
    c.approval = a;
    c.approval_timeout_s = 120;
    c.observation_timeout_s = 10;
    return c;
  }
  Clock::time_point t0 = Clock::time_point{} + 1000s;
  Recorder fx;
  Replies replies;
};

}  // namespace

TEST_F(Lifecycle, AMotionIsSentCountedOnTheLedgerAndCompletesOnANewerFrame) {
  MotionLifecycle m(cfg(), DeltaVLedger(), fx);
  m.request(forward(1), replies.sink(), t0);
  EXPECT_EQ(fx.take(), (Lines{"publish 1", "count motions_sent", "ledger 0.60 m"}));
  EXPECT_EQ(m.pending_id(), 1u);
  m.frame(999, "old.png", t0 + 1s);  // stamped before the command
  EXPECT_EQ(fx.take(), (Lines{"count stale_observations_ignored"}));
  EXPECT_TRUE(replies.got.empty());
  m.frame(1001, "new.png", t0 + 1s);
  EXPECT_EQ(fx.take(), (Lines{"count motions_completed"}));
  ASSERT_EQ(replies.got.size(), 1u);
  EXPECT_FALSE(replies.got[0].is_error);
  EXPECT_NE(replies.text(0).find("observation received (frame new.png)"), std::string::npos);
  EXPECT_EQ(replies.got[0].structured["observation_stamp_ns"], 1001u);
  EXPECT_EQ(replies.got[0].structured["delta_v"]["used"], 0.6);
  EXPECT_EQ(m.pending_id(), 0u);
  m.frame(1002, "later.png", t0 + 2s);
  EXPECT_TRUE(fx.take().empty()) << "no motion in flight: a frame is nothing to control";
}

TEST_F(Lifecycle, ASecondMotionIsRefusedWhileOneIsInFlightOrWaiting) {
  MotionLifecycle m(cfg(false, sm::control::Approval::Each), DeltaVLedger(), fx);
  m.request(forward(1), replies.sink(), t0);
  auto why = m.refusal();
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("command 1 is still waiting for the operator's approval"), std::string::npos) << *why;
  m.request(forward(2), replies.sink(), t0);  // the wiring asks first, but a slip must not send
  ASSERT_EQ(replies.got.size(), 1u);
  EXPECT_TRUE(replies.got[0].is_error);
  EXPECT_EQ(m.awaiting_id(), 1u);
}

TEST_F(Lifecycle, AnApprovedMotionIsSentAndNamesWhoApprovedIt) {
  MotionLifecycle m(cfg(false, sm::control::Approval::Each), DeltaVLedger(), fx);
  m.request(forward(7), replies.sink(), t0);
  EXPECT_EQ(fx.take(), (Lines{"approval 7 pending", "event I approval_requested"}));
  auto wrong = m.approve(8, "alice", t0 + 1s);
  EXPECT_FALSE(wrong.ok);
  EXPECT_EQ(wrong.message, "no motion 8 is waiting for approval (motion 7 is)");
  auto ok = m.approve(7, "alice", t0 + 2s);
  EXPECT_TRUE(ok.ok);
  EXPECT_EQ(ok.message, "motion 7 approved and sent");
  EXPECT_EQ(fx.take(), (Lines{"count approvals", "approval 7 approved by alice", "publish 7", "count motions_sent", "ledger 0.60 m"}));
  m.frame(1001, "f.png", t0 + 3s);
  ASSERT_EQ(replies.got.size(), 1u);
  EXPECT_NE(replies.text(0).find("(approved by alice) | observation received"), std::string::npos) << replies.text(0);
}

TEST_F(Lifecycle, AnApprovedMotionThatCannotBePublishedSaysSo) {
  MotionLifecycle m(cfg(false, sm::control::Approval::Each), DeltaVLedger(), fx);
  m.request(forward(3), replies.sink(), t0);
  fx.take();
  fx.publish_error = "Not sent: no backend is subscribed to motion commands (is gateway_redis running?).";
  auto r = m.approve(3, "alice", t0);
  EXPECT_EQ(r.message, "motion 3 approved, but it could not be sent (see its result)");
  EXPECT_EQ(fx.take(), (Lines{"count approvals", "approval 3 approved by alice", "publish-failed 3"}));
  ASSERT_EQ(replies.got.size(), 1u);
  EXPECT_TRUE(replies.got[0].is_error);
  EXPECT_EQ(replies.text(0), fx.publish_error);
  EXPECT_EQ(m.ledger().used(), 0.0) << "nothing sent, nothing spent";
}

TEST_F(Lifecycle, ADeniedMotionIsNotSentAndTheModelReadsTheReason) {
  MotionLifecycle m(cfg(false, sm::control::Approval::Translations), DeltaVLedger(), fx);
  Motion turn;
  turn.id = 1;
  turn.r = {0, 0, 10};
  turn.text = "Attitude change sent";
  m.request(turn, replies.sink(), t0);  // translations only: a turn goes out at once
  EXPECT_EQ(fx.take(), (Lines{"publish 1", "count motions_sent", "ledger 0.00 m"})) << "a turn costs no delta-v but is a motion";
  m.frame(1001, "f.png", t0 + 1s);
  fx.take();
  m.request(forward(2), replies.sink(), t0 + 2s);
  fx.take();
  EXPECT_FALSE(m.deny(2, "bob", "").ok) << "a denial needs a reason";
  auto r = m.deny(2, "bob", "too close to the mock-up");
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(fx.take(), (Lines{"count denials", "approval 2 denied by bob: too close to the mock-up", "event W motion_denied"}));
  ASSERT_EQ(replies.got.size(), 2u);
  EXPECT_TRUE(replies.got[1].is_error);
  EXPECT_NE(replies.text(1).find("Denied by the operator: too close to the mock-up. The motion (dx +0.600 m) was not executed"),
            std::string::npos)
      << replies.text(1);
  EXPECT_EQ(replies.got[1].structured["denied"], true);
  EXPECT_EQ(m.awaiting_id(), 0u);
}

TEST_F(Lifecycle, AMotionNotDecidedInTimeIsNotExecuted) {
  MotionLifecycle m(cfg(false, sm::control::Approval::Each), DeltaVLedger(), fx);
  m.request(forward(4), replies.sink(), t0);
  fx.take();
  m.tick(t0 + 119s);
  EXPECT_TRUE(fx.take().empty());
  m.tick(t0 + 120s);
  EXPECT_EQ(fx.take(),
            (Lines{"count approval_timeouts", "approval 4 timed_out by control: no decision within 120 s", "event W approval_timeout"}));
  ASSERT_EQ(replies.got.size(), 1u);
  EXPECT_NE(replies.text(0).find("within 120 s: it was not executed and the robot holds where it is"), std::string::npos);
  EXPECT_FALSE(m.approve(4, "alice", t0 + 121s).ok) << "too late";
}

// A streaming robot (timed): frames keep coming while it moves; only one received after the
// modelled end of the motion (latency 0.1 + 2.0 s leg + 0.2 s settle) observes it. Its stamp, on
// the robot's clock, is never compared with ours.
TEST_F(Lifecycle, TimedCompletionTakesTheFirstFrameReceivedAfterTheModelledEnd) {
  MotionLifecycle m(cfg(true), DeltaVLedger(), fx);
  m.request(forward(1), replies.sink(), t0);
  fx.take();
  m.frame(5, "mid.png", t0 + 2200ms);  // the robot's clock is far behind: stamp 5
  EXPECT_EQ(fx.take(), (Lines{"count stale_observations_ignored"}));
  m.frame(6, "end.png", t0 + 2350ms);
  EXPECT_EQ(fx.take(), (Lines{"count motions_completed"}));
  ASSERT_EQ(replies.got.size(), 1u);
  EXPECT_EQ(replies.got[0].structured["observation_stamp_ns"], 6u);
}

TEST_F(Lifecycle, HalfWayWithoutAnObservationTheSameSampleIsSentOnceMore) {
  MotionLifecycle m(cfg(), DeltaVLedger(), fx);
  m.request(forward(1), replies.sink(), t0);
  fx.take();
  m.tick(t0 + 4900ms);
  EXPECT_TRUE(fx.take().empty());
  m.tick(t0 + 5s);
  EXPECT_EQ(fx.take(), (Lines{"republish 1", "count motions_resent", "event W motion_resent"}));
  m.tick(t0 + 6s);
  EXPECT_TRUE(fx.take().empty()) << "once only";
  m.frame(1001, "f.png", t0 + 7s);
  ASSERT_EQ(replies.got.size(), 1u);
  EXPECT_FALSE(replies.got[0].is_error);
  EXPECT_EQ(m.ledger().motions(), 1u) << "a resend is not a second motion";
}

TEST_F(Lifecycle, AStreamingRobotsMotionIsNeverResentAndEndsUnobserved) {
  MotionLifecycle m(cfg(true), DeltaVLedger(), fx);
  m.request(forward(1), replies.sink(), t0);
  fx.take();
  m.tick(t0 + 2300ms + 9s);  // 9 s after the modelled end
  EXPECT_TRUE(fx.take().empty()) << "timed: no resend (the robot's bridge is not ours to dedupe)";
  m.tick(t0 + 12400ms);
  EXPECT_EQ(fx.take(), (Lines{"count motions_unobserved", "event W observation_timeout"}));
  ASSERT_EQ(replies.got.size(), 1u);
  EXPECT_TRUE(replies.got[0].is_error);
  EXPECT_NE(replies.text(0).find("but no observation newer than the command arrived within 12.4 s: its effect is unknown"),
            std::string::npos)
      << replies.text(0);
  EXPECT_EQ(replies.got[0].structured["sent"], true);
  EXPECT_EQ(replies.got[0].structured["delta_v"]["used"], 0.6) << "a kinematic motion that went out is counted, observed or not";
}

TEST_F(Lifecycle, TheEstopInterruptsTheMotionInFlightStopsFirstAndRefusesUntilReset) {
  MotionLifecycle m(cfg(true), DeltaVLedger(), fx);
  m.request(forward(1), replies.sink(), t0);
  fx.take();
  auto r = m.engage_estop("hand on the button (alice)");
  EXPECT_EQ(r.message, "e-stop engaged: motion 1 interrupted");
  EXPECT_EQ(fx.take(), (Lines{"stop engaged #1 cancelled 1", "count estops", "event E estop_engaged"}));
  ASSERT_EQ(replies.got.size(), 1u);
  EXPECT_NE(replies.text(0).find("INTERRUPTED: the operator engaged the emergency stop (hand on the button (alice))"), std::string::npos);
  EXPECT_EQ(replies.got[0].structured["estop"], true);
  m.frame(2000, "after.png", t0 + 5s);
  EXPECT_EQ(replies.got.size(), 1u) << "the interrupted motion is not completed later";
  auto why = m.refusal();
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("emergency stop is engaged (hand on the button (alice))"), std::string::npos);
  EXPECT_EQ(fx.take(), (Lines{"count refusals"}));
  EXPECT_EQ(m.engage_estop("again (bob)").message, "e-stop already engaged (engaged again)");
  fx.take();
  EXPECT_EQ(m.reset_estop("alice").message, "e-stop released");
  EXPECT_EQ(fx.take(), (Lines{"stop released #2 cancelled 0", "event I estop_reset"}));
  EXPECT_FALSE(m.refusal());
  EXPECT_EQ(m.reset_estop("alice").message, "the e-stop is not engaged");
}

TEST_F(Lifecycle, TheEstopCancelsAMotionWaitingForTheOperator) {
  MotionLifecycle m(cfg(false, sm::control::Approval::Each), DeltaVLedger(), fx);
  m.request(forward(9), replies.sink(), t0);
  fx.take();
  auto r = m.engage_estop("e-stop (console)");
  EXPECT_EQ(r.message, "e-stop engaged");
  EXPECT_EQ(fx.take(), (Lines{"stop engaged #1 cancelled 0", "count estops", "approval 9 cancelled by control: e-stop: e-stop (console)",
                              "event E estop_engaged"}));
  ASSERT_EQ(replies.got.size(), 1u);
  EXPECT_NE(replies.text(0).find("before the motion (dx +0.600 m) was approved; it was not executed"), std::string::npos)
      << replies.text(0);
  EXPECT_FALSE(m.approve(9, "alice", t0).ok);
}

// cw: the backend reports what the motion spent with the capture that observes it; the motion
// completes when both are in, and is charged the difference.
TEST_F(Lifecycle, AnOrbitalLedgerChargesWhatTheBackendReportsWithTheObservation) {
  MotionLifecycle m(cfg(), DeltaVLedger(DeltaVLedger::Unit::MetresPerSecond), fx);
  m.propulsion(900, 0.50);
  m.request(forward(1), replies.sink(), t0);
  EXPECT_EQ(fx.take(), (Lines{"publish 1", "count motions_sent"})) << "nothing is predicted for an orbital ledger";
  m.frame(1001, "f.png", t0 + 1s);
  EXPECT_TRUE(fx.take().empty()) << "waits for the report that comes with the capture";
  m.propulsion(1001, 0.58);
  EXPECT_EQ(fx.take(), (Lines{"ledger 0.08 m/s", "count motions_completed"}));
  ASSERT_EQ(replies.got.size(), 1u);
  EXPECT_NEAR(replies.got[0].structured["delta_v"]["used"].get<double>(), 0.08, 1e-12);
  // the next: its report never comes
  m.request(forward(2), replies.sink(), t0 + 2s);
  m.frame(1002, "g.png", t0 + 3s);
  fx.take();
  m.tick(t0 + 12s);
  EXPECT_EQ(fx.take(), (Lines{"event W delta_v_unknown", "ledger 0.08 m/s", "count motions_completed"}));
  EXPECT_NEAR(m.ledger().used(), 0.08, 1e-12) << "an unknown cost counts nothing";
}

TEST_F(Lifecycle, ANewEpisodeWaitsForNoMotionAndStartsAFreshLedger) {
  MotionLifecycle m(cfg(), DeltaVLedger(DeltaVLedger::Unit::Metres, 5.0), fx);
  m.request(forward(1), replies.sink(), t0);
  EXPECT_THROW(m.begin_episode(DeltaVLedger(DeltaVLedger::Unit::Metres, 5.0), 5000), std::runtime_error);
  m.frame(1001, "f.png", t0 + 1s);
  fx.take();
  m.begin_episode(DeltaVLedger(DeltaVLedger::Unit::Metres, 3.0), 5000);
  EXPECT_EQ(fx.take(), (Lines{"ledger 0.00 m"}));
  EXPECT_EQ(m.ledger().budget(), 3.0);
  m.request(forward(2, 0.4), replies.sink(), t0 + 2s);
  fx.take();
  m.reset_ledger();
  EXPECT_EQ(fx.take(), (Lines{"ledger 0.00 m"}));
}
