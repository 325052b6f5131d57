// gateway.Redis against a real redis-server and real DDS: Redis -> DDS with the backend's stamps and
// no stale frames, DDS -> Redis in radians, malformed payloads rejected with a reason, Redis restart.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "spacemind/codec/png.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/redis/client.hpp"
#include "spacemind/redis/contract.hpp"
#include "support/bus_test.hpp"
#include "support/components.hpp"

using namespace std::chrono_literals;
namespace ct = sm::contract;

namespace {

std::string image_json(std::uint64_t ts, int w = 8, int h = 6) {
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h * 3, 200);
  return ct::image_message(std::to_string(ts) + ".png", ts, w, h, sm::codec::encode_png(px.data(), w, h, 3));
}

class GatewayTest : public sm::test::BusTest {
 protected:
  // The backend's side of topic.pose_change (subscribed before any motion is written)...
  void listen_for_motions(sm::redis::Client& sub) {
    std::string err;
    ASSERT_TRUE(sub.connect({"127.0.0.1", redis_.port()}, &err)) << err;
    ASSERT_TRUE(sub.subscribe({ct::kPoseChangeChannel}, &err)) << err;
  }
  // ...and what it heard there within 5 s (at most n messages).
  static std::vector<sm::redis::Message> heard(sm::redis::Client& sub, std::size_t n) {
    std::vector<sm::redis::Message> got;
    std::string err;
    const auto deadline = std::chrono::steady_clock::now() + 5s;
    while (got.size() < n && std::chrono::steady_clock::now() < deadline)
      if (!sub.read_messages(&got, 100, &err)) break;
    return got;
  }
  void SetUp() override {
    BusTest::SetUp();
    images_ = reader<sm::Image>(sm::topics::kImage, sm::bus::QosPreset::BulkImage);
    lidar_ = reader<sm::Lidar>(sm::topics::kLidar, sm::bus::QosPreset::State);
    events_ = reader<sm::Event>(sm::topics::kEvent, sm::bus::QosPreset::Telemetry);
    gw_ = sm::test::start_component(*host_, "gateway.Redis", "gateway_redis",
                                    {{"redis_port", std::to_string(redis_.port())}, {"max_payload_mib", "1"}, {"poll_hz", "20"}});
    ASSERT_TRUE(gw_);
    std::string err;
    ASSERT_TRUE(redis_cli_.connect({"127.0.0.1", redis_.port()}, &err)) << err;
    ASSERT_TRUE(images_->wait_for_match(1, 10s));
    ASSERT_TRUE(events_->wait_for_match(1, 10s));
    wait_for_subscriber();  // the gateway is connected and subscribed: a condition on the Redis server
    // Handshake: until the gateway's writers have discovered our readers, samples may not be
    // delivered. Repeat a first frame and a first scan until each has arrived, each with a new stamp
    // below 100: the gateway rightly drops a repeated stamp, so repeating stamp 1 after a first copy
    // was lost could never succeed (the cause of the old failure under load).
    bool image_seen = false, lidar_seen = false;
    for (int i = 0; i < 50 && !(image_seen && lidar_seen); ++i) {
      if (!image_seen) {
        publish_image(image_json(static_cast<std::uint64_t>(i + 1)));
        image_seen = images_->take_wait(200ms).has_value();
      }
      if (!lidar_seen) {
        redis_cli_.command({"SET", ct::kLidarKey, R"({"timestamp":")" + std::to_string(i + 1) + R"(","points":[1,2,3]})"}, &err);
        lidar_seen = lidar_->take_wait(200ms).has_value();
      }
    }
    ASSERT_TRUE(image_seen && lidar_seen) << "handshake with the gateway failed";
    redis_cli_.command({"DEL", ct::kLidarKey}, &err);
  }
  void TearDown() override {
    if (gw_) gw_->stop();
    gw_.reset();
  }
  // PUBSUB NUMSUB: the gateway's SUBSCRIBE has reached the server.
  void wait_for_subscriber() {
    for (int i = 0; i < 100; ++i) {
      std::string err;
      auto r = redis_cli_.command({"PUBSUB", "NUMSUB", ct::kImageChannel}, &err);
      if (r && r->elements.size() == 2 && r->elements[1].integer > 0) return;
      std::this_thread::sleep_for(50ms);  // polling the server's subscriber count
    }
    FAIL() << "gateway never subscribed";
  }
  void publish_image(const std::string& payload) {
    std::string err;
    if (!redis_cli_.connected()) ASSERT_TRUE(redis_cli_.connect({"127.0.0.1", redis_.port()}, &err)) << err;
    ASSERT_TRUE(redis_cli_.command({"PUBLISH", ct::kImageChannel, payload}, &err)) << err;
  }
  // The next frame from the test itself: handshake frames (stamps below 100) still in flight are skipped.
  std::optional<sm::Image> next_image(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (auto now = std::chrono::steady_clock::now(); now < deadline; now = std::chrono::steady_clock::now()) {
      auto img = images_->take_wait(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now));
      if (img && img->header().stamp_ns() >= 100) return img;
    }
    return std::nullopt;
  }
  std::optional<sm::Event> await_event(const std::string& id, const std::string& text, std::chrono::milliseconds timeout) {
    auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      auto e = events_->take_wait(100ms);
      if (e && e->id() == id && e->message().find(text) != std::string::npos) return e;
    }
    return std::nullopt;
  }

  sm::test::RedisServer redis_;
  std::unique_ptr<sm::bus::Reader<sm::Image>> images_;
  std::unique_ptr<sm::bus::Reader<sm::Lidar>> lidar_;
  std::unique_ptr<sm::bus::Reader<sm::Event>> events_;
  std::unique_ptr<sm::Component> gw_;
  sm::redis::Client redis_cli_;
};

TEST_F(GatewayTest, ImageArrivesOnDdsWithTheBackendTimestampAsPng) {
  publish_image(image_json(1751597219123456789ull));
  auto img = next_image(5s);
  ASSERT_TRUE(img);
  EXPECT_EQ(img->header().stamp_ns(), 1751597219123456789ull) << "the backend's timestamp is kept";
  EXPECT_EQ(img->encoding(), "png");
  EXPECT_EQ(img->width(), 8u);
  EXPECT_EQ(img->height(), 6u);
  std::string err;
  auto decoded = sm::codec::decode_png(img->data().data(), img->data().size(), &err);
  ASSERT_TRUE(decoded) << err;
  EXPECT_EQ(decoded->pixels[0], 200);
}

TEST_F(GatewayTest, StaleOrRepeatedFramesAreNeverPublishedAsNew) {
  publish_image(image_json(2000));
  ASSERT_TRUE(next_image(5s));
  publish_image(image_json(2000));  // same frame again
  publish_image(image_json(1500));  // older
  publish_image(image_json(2500));
  auto next = next_image(5s);
  ASSERT_TRUE(next);
  EXPECT_EQ(next->header().stamp_ns(), 2500u);
  EXPECT_FALSE(next_image(300ms));
}

TEST_F(GatewayTest, LidarKeyBecomesALidarSampleOnlyWhenItChanges) {
  std::string err;
  ASSERT_TRUE(redis_cli_.command({"SET", ct::kLidarKey, R"({"timestamp":"100","points":[1,2,3,4,5,6],"total_points":900})"}, &err));
  // Skip what the handshake may still have in flight (stamps below 100).
  std::optional<sm::Lidar> l;
  auto deadline = std::chrono::steady_clock::now() + 5s;
  while (std::chrono::steady_clock::now() < deadline && !(l && l->header().stamp_ns() == 100u)) l = lidar_->take_wait(200ms);
  ASSERT_TRUE(l && l->header().stamp_ns() == 100u);
  EXPECT_EQ(l->xyz().size(), 6u);
  EXPECT_EQ(l->total_points(), 900u);
  auto again = lidar_->take_wait(400ms);
  EXPECT_FALSE(again && again->header().stamp_ns() >= 100u) << "the unchanged key is polled but not republished";
}

TEST_F(GatewayTest, MalformedPayloadsAreRejectedWithAReasonAndTheGatewayCarriesOn) {
  struct Case {
    std::string payload, reason;
  };
  std::string huge(2 * 1024 * 1024, 'x');
  std::string good = image_json(42);
  std::string truncated = good.substr(0, good.size() - 40) + "\"}";
  const std::vector<Case> cases = {
      {"{not json", "not valid JSON"},
      {R"({"timestamp":"12","width":"eight","height":6,"data":""})", "field 'width'"},
      {R"({"timestamp":12.5,"width":8,"height":6,"data":""})", "decimal ns string"},
      {"{\"data\":\"" + huge + "\"}", "exceeds max_payload_mib"},
      {truncated, "field 'data'"},
      {image_json(43, 8, 6).replace(image_json(43, 8, 6).find("\"width\":8"), 9, "\"width\":9"), "PNG is 8x6 but the message says 9x6"},
  };
  // Handshake: until the gateway's event writer has discovered our reader, events are not delivered
  // (volatile); repeat a first bad payload until its rejection is seen.
  bool seen = false;
  for (int i = 0; i < 40 && !seen; ++i) {
    publish_image("[1]");  // a reason none of the cases below uses (repeats are rate-limited)
    seen = await_event("payload_rejected", "expected a JSON object, got array", 250ms).has_value();
  }
  ASSERT_TRUE(seen) << "no rejection event at all";
  for (const auto& c : cases) {
    while (events_->take()) {}
    publish_image(c.payload);
    EXPECT_TRUE(await_event("payload_rejected", c.reason, 5s)) << "expected a rejection naming: " << c.reason;
  }
  publish_image(image_json(9000));
  auto img = next_image(5s);
  ASSERT_TRUE(img) << "gateway stopped after bad input";
  EXPECT_EQ(img->header().stamp_ns(), 9000u);
  EXPECT_GE(gw_->counter("payloads_rejected"), cases.size());
}

TEST_F(GatewayTest, ReconnectsAfterARedisRestartWithoutLosingItsDdsSide) {
  publish_image(image_json(100));
  ASSERT_TRUE(next_image(5s));
  redis_cli_.close();
  redis_.stop();
  redis_.start();  // same port, empty server
  std::string err;
  ASSERT_TRUE(redis_cli_.connect({"127.0.0.1", redis_.port()}, &err)) << err;
  wait_for_subscriber();  // the gateway found the new server and subscribed again
  publish_image(image_json(200));
  auto img = next_image(5s);
  ASSERT_TRUE(img) << "no frame after the restart";
  EXPECT_EQ(img->header().stamp_ns(), 200u);
}

// A topic.img message that never reached the gateway (a reconnect, a slow subscriber) is recovered
// from latest_image_data, once.
TEST_F(GatewayTest, ALostTopicImgIsRecoveredFromTheLatestImageKey) {
  std::string err;
  ASSERT_TRUE(redis_cli_.command({"SET", ct::kImageKey, image_json(300)}, &err)) << err;  // no PUBLISH
  auto img = next_image(5s);
  ASSERT_TRUE(img) << "the frame in the key never reached DDS";
  EXPECT_EQ(img->header().stamp_ns(), 300u);
  EXPECT_GE(gw_->counter("images_recovered"), 1u);
  EXPECT_FALSE(next_image(400ms)) << "an unchanged key is not republished";
  publish_image(image_json(300));  // the same frame arriving late on the channel is not new either
  EXPECT_FALSE(next_image(400ms));
}

// A gateway started after the backend puts the newest frame on DDS at once, not at the next capture.
TEST(GatewayBootstrap, AGatewayStartedAfterTheBackendPublishesTheNewestFrameAtOnce) {
  sm::test::use_loopback_transport();
  const int domain = sm::test::unique_domain();
  sm::bus::Participant host({domain, "host", ""}), world({domain, "world", ""});
  sm::test::RedisServer redis;
  sm::redis::Client cli;
  std::string err;
  ASSERT_TRUE(cli.connect({"127.0.0.1", redis.port()}, &err)) << err;
  ASSERT_TRUE(cli.command({"SET", ct::kImageKey, image_json(5000)}, &err)) << err;  // the backend's last capture
  ct::LidarMessage scan;
  scan.stamp_ns = 5000;
  scan.xyz = {4.0f, 0.0f, 0.0f};
  scan.total_points = 1;
  ASSERT_TRUE(cli.command({"SET", ct::kLidarKey, ct::lidar_message(scan)}, &err)) << err;
  ct::PoseTruth truth;
  truth.stamp_ns = 5000;
  truth.relative_position = {0, 0, 4};
  ASSERT_TRUE(cli.command({"SET", ct::kPoseTruthKey, ct::pose_truth_message(truth)}, &err)) << err;
  sm::bus::Reader<sm::Image> images(world, sm::topics::kImage, sm::bus::QosPreset::BulkImage);
  auto gw = sm::test::start_component(host, "gateway.Redis", "gateway_redis", {{"redis_port", std::to_string(redis.port())}});
  ASSERT_TRUE(gw);
  auto img = images.take_wait(10s);
  ASSERT_TRUE(img) << "no frame without a new capture";
  EXPECT_EQ(img->header().stamp_ns(), 5000u);
  // and a reader that joins later still gets it (the newest frame stays on DDS)
  sm::bus::Reader<sm::Image> late(world, sm::topics::kImage, sm::bus::QosPreset::BulkImage);
  auto again = late.take_wait(10s);
  ASSERT_TRUE(again) << "a late reader got no frame";
  EXPECT_EQ(again->header().stamp_ns(), 5000u);
  // so do the scan (control's keep-out needs it) and the truth (the referee judges on it), for
  // readers that join after the gateway published them
  for (int i = 0; i < 200 && (gw->counter("lidar_published") < 1 || gw->counter("truth_published") < 1); ++i)
    std::this_thread::sleep_for(50ms);  // polling the gateway's counters: they have no signal to wait on
  ASSERT_GE(gw->counter("lidar_published"), 1u);
  ASSERT_GE(gw->counter("truth_published"), 1u);
  sm::bus::Reader<sm::Lidar> late_scan(world, sm::topics::kLidar, sm::bus::QosPreset::State);
  auto l = late_scan.take_wait(10s);
  ASSERT_TRUE(l) << "a late reader got no scan";
  EXPECT_EQ(l->header().stamp_ns(), 5000u);
  sm::bus::Reader<sm::PoseTruth> late_truth(world, sm::topics::kPoseTruth, sm::bus::QosPreset::State);
  auto t = late_truth.take_wait(10s);
  ASSERT_TRUE(t) << "a late referee got no truth";
  gw->stop();
}

TEST_F(GatewayTest, PoseChangeOnDdsIsPublishedToRedisInRadians) {
  sm::redis::Client sub;
  std::string err;
  ASSERT_TRUE(sub.connect({"127.0.0.1", redis_.port()}, &err));
  ASSERT_TRUE(sub.subscribe({ct::kPoseChangeChannel, ct::kExposureChannel}, &err));
  sm::bus::Writer<sm::PoseChange> w(*world_, sm::topics::kPoseChange, sm::bus::QosPreset::Command);
  sm::bus::Writer<sm::Exposure> we(*world_, sm::topics::kExposure, sm::bus::QosPreset::Command);
  ASSERT_TRUE(w.wait_for_match(1, 10s));
  ASSERT_TRUE(we.wait_for_match(1, 10s));
  sm::PoseChange c;
  c.command_id(7);
  c.dx(1.5);
  c.dyaw(0.1745);
  ASSERT_TRUE(w.write(c));
  sm::Exposure e;
  e.exposure_ev(-2);
  ASSERT_TRUE(we.write(e));
  std::vector<sm::redis::Message> got;
  auto deadline = std::chrono::steady_clock::now() + 5s;
  while (got.size() < 2 && std::chrono::steady_clock::now() < deadline) ASSERT_TRUE(sub.read_messages(&got, 100, &err));
  ASSERT_EQ(got.size(), 2u);
  auto pc = ct::parse_pose_change(got[0].channel == ct::kPoseChangeChannel ? got[0].payload : got[1].payload, &err);
  ASSERT_TRUE(pc) << err;
  EXPECT_DOUBLE_EQ(pc->dx, 1.5);
  EXPECT_DOUBLE_EQ(pc->dyaw, 0.1745);
  EXPECT_EQ(pc->timestamp, std::to_string(c.header().stamp_ns()));
  auto ev = ct::parse_exposure(got[0].channel == ct::kExposureChannel ? got[0].payload : got[1].payload, &err);
  ASSERT_TRUE(ev);
  EXPECT_DOUBLE_EQ(*ev, -2.0);
}

// Control's resend of a motion (the same command id and stamp) reaches the backend only if the
// first copy did not: the stamp of the last command forwarded is kept in Redis, so that also a
// restarted gateway (a fresh instance) never makes a motion twice (tests/system/test_faults.cpp: kill-io).
TEST_F(GatewayTest, AResentCommandIsForwardedOnlyOnceAlsoByARestartedGateway) {
  sm::redis::Client sub;
  std::string err;
  listen_for_motions(sub);
  sm::bus::Writer<sm::PoseChange> w(*world_, sm::topics::kPoseChange, sm::bus::QosPreset::Command);
  ASSERT_TRUE(w.wait_for_match(1, 10s));
  sm::PoseChange c;
  c.command_id(11);
  c.dx(1.0);
  const std::uint64_t stamp = sm::bus::now_ns();  // the motion's identity for the backend (and recent: not expired)
  c.header().stamp_ns(stamp);
  ASSERT_TRUE(w.write(c));
  std::vector<sm::redis::Message> got = heard(sub, 1);
  ASSERT_EQ(got.size(), 1u);
  auto key = redis_cli_.command({"GET", std::string("spacemind:gateway:last_forwarded:") + ct::kPoseChangeChannel}, &err);
  ASSERT_TRUE(key && key->type == sm::redis::Reply::Type::String) << err;
  EXPECT_EQ(key->str, std::to_string(stamp)) << "kept in Redis, for a gateway that starts after this one";
  // the resend, to this instance and (the key cleared from its memory only) as a fresh one sees it
  ASSERT_TRUE(w.write(c));
  for (int i = 0; i < 100 && gw_->counter("commands_duplicate") < 1; ++i) std::this_thread::sleep_for(20ms);  // counter polling, bounded
  EXPECT_EQ(gw_->counter("commands_duplicate"), 1u);
  gw_->stop();
  auto fresh = sm::test::start_component(*host_, "gateway.Redis", "gateway_redis2", {{"redis_port", std::to_string(redis_.port())}});
  ASSERT_TRUE(fresh);
  ASSERT_TRUE(w.wait_for_match(1, 10s));
  ASSERT_TRUE(w.write(c));
  for (int i = 0; i < 250 && fresh->counter("commands_duplicate") < 1; ++i) std::this_thread::sleep_for(20ms);  // counter polling, bounded
  EXPECT_EQ(fresh->counter("commands_duplicate"), 1u) << "the restarted gateway knew it from Redis";
  c.header().stamp_ns(stamp + 1);  // the next command goes through
  ASSERT_TRUE(w.write(c));
  got = heard(sub, 1);
  ASSERT_EQ(got.size(), 1u) << "only the new command reached the backend";
  auto pc = ct::parse_pose_change(got[0].payload, &err);
  ASSERT_TRUE(pc) << err;
  EXPECT_EQ(pc->timestamp, std::to_string(stamp + 1));
  fresh->stop();
}

// A motion stamped longer ago than control's observation timeout is one control has given up on
// (it arrived after a link outage, say): the gateway drops it with an event and executes nothing;
// a fresh one right after goes through. Before, any stamp was forwarded.
TEST_F(GatewayTest, AMotionOlderThanTheObservationTimeoutIsDroppedNotExecuted) {
  sm::redis::Client sub;
  std::string err;
  listen_for_motions(sub);
  sm::bus::Writer<sm::PoseChange> w(*world_, sm::topics::kPoseChange, sm::bus::QosPreset::Command);
  ASSERT_TRUE(w.wait_for_match(1, 10s));
  sm::PoseChange late;
  late.command_id(21);
  late.dx(0.5);
  late.header().stamp_ns(sm::bus::now_ns() - 20'000'000'000ULL);  // 20 s ago; the observation timeout is 10 s
  ASSERT_TRUE(w.write(late));
  for (int i = 0; i < 250 && gw_->counter("commands_expired") < 1; ++i) std::this_thread::sleep_for(20ms);  // counter polling, bounded
  EXPECT_EQ(gw_->counter("commands_expired"), 1u);
  sm::PoseChange fresh;
  fresh.command_id(22);
  fresh.dx(0.25);
  ASSERT_TRUE(w.write(fresh));
  const auto got = heard(sub, 1);
  ASSERT_EQ(got.size(), 1u) << "only the fresh motion reaches the backend";
  auto pc = ct::parse_pose_change(got[0].payload, &err);
  ASSERT_TRUE(pc) << err;
  EXPECT_DOUBLE_EQ(pc->dx, 0.25);
}

}  // namespace

// Warm episodes fail closed: the gateway refuses an episode whose scene no backend reset (nobody
// listens for the reset, the backend refuses it, or never answers), so no episode flies in the
// last one's scene; a backend that answers ok lets it begin.
TEST_F(GatewayTest, AWarmEpisodeIsRefusedUnlessTheBackendResetTheScene) {
  sm::bus::Client<sm::Command, sm::CommandAck> commands(*world_, sm::topics::kCommandService);
  ASSERT_TRUE(commands.wait_for_service(10s));
  auto begin = [&](const std::string& args) {
    sm::Command c;
    c.target("gateway_redis");
    c.name("begin_episode");
    c.args_json(args);
    return commands.call(c, 10s);
  };
  const std::string scene = R"({"scene": ["sm-sim", "--satellite", "IBEX"], "params": {"scene_reset_timeout_s": "0.5"}})";
  auto nobody = begin(scene);
  ASSERT_TRUE(nobody);
  EXPECT_FALSE(nobody->accepted());
  EXPECT_NE(nobody->message().find("no backend listens"), std::string::npos) << nobody->message();

  // a backend: listens on the reset channel and answers as told
  std::atomic<int> mode{0};  // 0: refuse, 1: stay silent, 2: ok
  std::atomic<bool> done{false};
  sm::redis::Client sub, answer;
  std::string err;
  ASSERT_TRUE(sub.connect({"127.0.0.1", redis_.port()}, &err)) << err;
  ASSERT_TRUE(answer.connect({"127.0.0.1", redis_.port()}, &err)) << err;
  ASSERT_TRUE(sub.subscribe({ct::kSceneResetChannel}, &err)) << err;
  std::thread backend([&] {
    while (!done) {
      std::vector<sm::redis::Message> msgs;
      std::string e;
      if (!sub.read_messages(&msgs, 100, &e)) return;
      for (const auto& m : msgs) {
        auto r = ct::parse_scene_reset(m.payload, &e);
        if (!r || mode == 1) continue;
        ct::SceneResetReply rep;
        rep.ok = mode == 2;
        rep.error = mode == 2 ? "" : "unknown satellite 'IBEX2'";
        rep.stamp_ns = 42;
        answer.command({"RPUSH", std::string(ct::kSceneResetReplyPrefix) + r->id, ct::scene_reset_reply_message(rep)}, &e);
      }
    }
  });
  auto refused = begin(scene);
  ASSERT_TRUE(refused);
  EXPECT_FALSE(refused->accepted());
  EXPECT_NE(refused->message().find("refused by the backend: unknown satellite"), std::string::npos) << refused->message();
  mode = 1;
  auto silent = begin(scene);
  ASSERT_TRUE(silent);
  EXPECT_FALSE(silent->accepted());
  EXPECT_NE(silent->message().find("did not answer within 0.500 s"), std::string::npos) << silent->message();
  mode = 2;
  auto ok = begin(scene);
  ASSERT_TRUE(ok);
  EXPECT_TRUE(ok->accepted()) << ok->message();
  EXPECT_EQ(gw_->counter("scene_resets"), 1u);
  done = true;
  backend.join();
}
