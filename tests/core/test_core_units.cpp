// Plain classes of the framework, without DDS: params, executor, heartbeat tracking.
#include <gtest/gtest.h>

#include <future>

#include "health_monitor.hpp"
#include "spacemind/core/executor.hpp"
#include "spacemind/params/params.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;

TEST(Params, DefaultsApplyAndValuesParseByType) {
  sm::Params p({sm::ParamSpec::Double("rate_hz", 5, "Hz", "rate").range(0.1, 100), sm::ParamSpec::Int("count", 3, "", "n"),
                sm::ParamSpec::Bool("on", false, "flag"), sm::ParamSpec::String("mode", "a", "m").one_of({"a", "b"})});
  EXPECT_TRUE(p.load({{"count", "7"}, {"on", "true"}}).empty());
  EXPECT_DOUBLE_EQ(p.get_double("rate_hz"), 5.0);
  EXPECT_EQ(p.get_int("count"), 7);
  EXPECT_TRUE(p.get_bool("on"));
  EXPECT_EQ(p.get_string("mode"), "a");
}

TEST(Params, BadValuesAreRejectedWithWhatIsExpected) {
  sm::ParamSpec rate = sm::ParamSpec::Double("rate_hz", 5, "Hz", "rate").range(0.1, 100);
  std::string err;
  EXPECT_FALSE(sm::parse_param(rate, "fast", &err));
  EXPECT_NE(err.find("a number in Hz between 0.1 and 100"), std::string::npos) << err;
  EXPECT_NE(err.find("'fast'"), std::string::npos) << err;
  EXPECT_FALSE(sm::parse_param(rate, "500", &err));
  EXPECT_FALSE(sm::parse_param(rate, "nan", &err));
  EXPECT_FALSE(sm::parse_param(rate, "inf", &err));
  EXPECT_FALSE(sm::parse_param(sm::ParamSpec::Int("n", 1, "", ""), "1.5", &err));
  EXPECT_FALSE(sm::parse_param(sm::ParamSpec::Bool("b", true, ""), "maybe", &err));
  EXPECT_FALSE(sm::parse_param(sm::ParamSpec::String("m", "a", "").one_of({"a", "b"}), "c", &err));
  EXPECT_NE(err.find("one of a, b"), std::string::npos) << err;
}

TEST(Params, MissingRequiredAndUnknownNamesAreReported) {
  sm::Params p({sm::ParamSpec::Required("port", sm::ParamType::Int, "", "redis port")});
  auto errors = p.load({{"prot", "1"}});
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_NE(errors[0].find("prot: unknown parameter"), std::string::npos);
  EXPECT_NE(errors[1].find("port: required parameter is missing"), std::string::npos);
}

TEST(Params, RuntimeSetRespectsFixedParams) {
  sm::Params p({sm::ParamSpec::Int("width", 10, "px", "w").fixed(), sm::ParamSpec::Int("n", 1, "", "n")});
  ASSERT_TRUE(p.load({}).empty());
  EXPECT_NE(p.set("width", "20").find("cannot be changed while running"), std::string::npos);
  EXPECT_EQ(p.set("n", "2"), "");
  EXPECT_EQ(p.get_int("n"), 2);
  EXPECT_NE(p.set("n", "x"), "");
  EXPECT_EQ(p.get_int("n"), 2) << "a rejected value leaves the old one";
}

TEST(Executor, RunsPostedTasksInOrderOnItsOwnThread) {
  sm::Executor ex;
  ex.start();
  std::vector<int> order;
  std::promise<std::thread::id> where;
  for (int i = 0; i < 100; ++i) ex.post([&order, i] { order.push_back(i); });
  ex.post([&] { where.set_value(std::this_thread::get_id()); });
  auto id = where.get_future().get();
  EXPECT_NE(id, std::this_thread::get_id());
  std::vector<int> expected(100);
  std::iota(expected.begin(), expected.end(), 0);
  EXPECT_EQ(order, expected);
}

// A task that throws is reported and the thread carries on (it used to end the process).
TEST(Executor, ATaskThatThrowsIsReportedAndTheNextStillRuns) {
  sm::Executor ex;
  std::promise<std::string> reported;
  ex.on_error([&](const std::string& what) { reported.set_value(what); });
  ex.start();
  ex.post([] { throw std::runtime_error("handler blew up"); });
  std::promise<void> next;
  ex.post([&] { next.set_value(); });
  EXPECT_EQ(next.get_future().wait_for(5s), std::future_status::ready);
  EXPECT_EQ(reported.get_future().get(), "handler blew up");
}

// A pool runs tasks side by side, refuses past its queue bound, and survives a throwing task.
TEST(WorkerPool, RunsSideBySideRefusesPastItsBoundAndSurvivesAThrow) {
  // everything the tasks touch is declared before the pool, so the pool (and its workers) ends first
  std::promise<std::string> error;
  std::promise<void> release_p;
  std::shared_future<void> release = release_p.get_future().share();
  std::promise<void> first_p, second_p, after;
  sm::WorkerPool pool(2, 1);
  pool.on_error([&](const std::string& what) { error.set_value(what); });
  ASSERT_TRUE(pool.post([&] {
    first_p.set_value();
    release.wait();
  }));
  ASSERT_EQ(first_p.get_future().wait_for(5s), std::future_status::ready);
  ASSERT_TRUE(pool.post([&] {
    second_p.set_value();
    release.wait();
  }));
  ASSERT_EQ(second_p.get_future().wait_for(5s), std::future_status::ready) << "a second task runs while the first waits";
  ASSERT_TRUE(pool.post([] { throw std::runtime_error("x"); }));  // queued (1 of 1)
  EXPECT_FALSE(pool.post([] {})) << "the queue is full";
  release_p.set_value();
  for (int i = 0; i < 100 && !pool.post([&] { after.set_value(); }); ++i) std::this_thread::yield();
  EXPECT_EQ(after.get_future().wait_for(5s), std::future_status::ready);
  auto reported = error.get_future();
  ASSERT_EQ(reported.wait_for(5s), std::future_status::ready);
  EXPECT_EQ(reported.get(), "x");
}

TEST(Executor, TimerFiresRepeatedlyUntilCancelled) {
  sm::Executor ex;
  ex.start();
  std::atomic<int> ticks{0};
  std::promise<void> three;
  auto id = ex.every(10ms, [&] {
    if (++ticks == 3) three.set_value();
  });
  ASSERT_EQ(three.get_future().wait_for(5s), std::future_status::ready);
  ex.cancel(id);
  std::promise<int> after;
  ex.post([&] { after.set_value(ticks.load()); });
  int at_cancel = after.get_future().get();
  std::promise<void> later;
  ex.every(50ms, [&, fired = false]() mutable {
    if (!fired) later.set_value();
    fired = true;
  });
  later.get_future().wait();
  EXPECT_EQ(ticks.load(), at_cancel) << "cancelled timer fired again";
}

TEST(HeartbeatTracker, ReportsSilenceOnceAndRecoveryOnce) {
  using K = sm::health::HeartbeatTracker::Kind;
  sm::health::HeartbeatTracker t;
  using C = sm::health::HeartbeatTracker::Clock;
  auto t0 = C::now();
  t.heard("camera", "sensors", 100, t0);
  EXPECT_TRUE(t.check(t0 + 2s, 2.5s).empty());
  auto c = t.check(t0 + 3s, 2.5s);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].kind, K::Silent);
  EXPECT_EQ(c[0].component, "camera");
  EXPECT_EQ(c[0].entry.process, "sensors");
  EXPECT_EQ(c[0].entry.pid, 100);
  EXPECT_TRUE(t.check(t0 + 4s, 2.5s).empty()) << "silence is reported once";
  t.heard("camera", "sensors", 100, t0 + 5s);
  c = t.check(t0 + 5s, 2.5s);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].kind, K::Recovered);
}

TEST(HeartbeatTracker, NewPidForAKnownComponentIsARestart) {
  using K = sm::health::HeartbeatTracker::Kind;
  sm::health::HeartbeatTracker t;
  auto t0 = sm::health::HeartbeatTracker::Clock::now();
  t.heard("camera", "sensors", 100, t0);
  t.heard("camera", "sensors", 200, t0 + 1s);
  auto c = t.check(t0 + 1s, 2.5s);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].kind, K::Restarted);
  EXPECT_EQ(c[0].old_pid, 100);
  EXPECT_EQ(c[0].entry.pid, 200);
  EXPECT_DOUBLE_EQ(c[0].silent_for_s, 1.0);
  EXPECT_TRUE(t.check(t0 + 2s, 2.5s).empty());
}

// The test support's Subprocess: once wait_exit() returns, output() holds everything written to
// the child's stdout until the pipe closes (bounded), not only what the reader had read when the
// exit was seen: a run's closing OUTCOME line was missed that way once in CI, the episode itself a
// success. Here the last bytes come 0.3 s after the child's exit, from what it left behind.
TEST(Subprocess, OutputAfterWaitExitHoldsEverythingWrittenUntilThePipeCloses) {
  sm::test::Subprocess p({"/bin/sh", "-c", "printf first; (sleep 0.3; printf last) & exit 0"});
  ASSERT_EQ(p.wait_exit(std::chrono::seconds(30)), 0);
  EXPECT_EQ(p.output(), "firstlast");
}
