// The bus across a process boundary: round trip per QoS preset, late joiners, large samples,
// request/reply with timeouts.
#include <gtest/gtest.h>

#include <condition_variable>
#include <mutex>
#include <numeric>
#include <thread>

#include "spacemind/core/bus.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using sm::bus::QosPreset;

namespace {

sm::Image make_image(std::size_t bytes, std::uint8_t salt) {
  sm::Image img;
  img.width(static_cast<uint32_t>(bytes));
  img.height(1);
  img.encoding("mono8");
  img.step(static_cast<uint32_t>(bytes));
  img.data().resize(bytes);
  for (std::size_t i = 0; i < bytes; ++i) img.data()[i] = static_cast<std::uint8_t>((i * 131 + salt) & 0xff);
  return img;
}

class BusTest : public ::testing::Test {
 protected:
  void SetUp() override {
    sm::test::use_loopback_transport();
    domain_ = sm::test::unique_domain();
  }
  // An echo process for prefix/qos and a participant of our own.
  std::unique_ptr<sm::test::Subprocess> start_echo(const std::string& prefix, QosPreset qos) {
    auto p = std::make_unique<sm::test::Subprocess>(std::vector<std::string>{sm::test::bus_echo_exe(), "--domain", std::to_string(domain_),
                                                                             "--prefix", prefix, "--qos", sm::bus::to_string(qos)});
    return p;
  }
  int domain_ = 0;
};

class BusPresetTest : public BusTest, public ::testing::WithParamInterface<QosPreset> {};

TEST_P(BusPresetTest, RoundTripThroughAnotherProcessDeliversTheSameBytes) {
  const QosPreset qos = GetParam();
  const std::string prefix = std::string("sm/test/rt_") + sm::bus::to_string(qos);
  auto echo = start_echo(prefix, qos);
  sm::bus::Participant p({domain_, "ping", ""});
  sm::bus::Writer<sm::Image> ping(p, prefix + "/ping", qos);
  sm::bus::Reader<sm::Image> pong(p, prefix + "/pong", qos);
  ASSERT_TRUE(ping.wait_for_match(1, 10s)) << echo->output();
  ASSERT_TRUE(pong.wait_for_match(1, 10s)) << echo->output();
  ASSERT_TRUE(echo->wait_for_output("ready", 10s)) << echo->output();

  sm::Image sent = make_image(64, 7);
  std::optional<sm::Image> got;
  // Reliable presets must deliver the first sample; best effort may lose one, so it gets retries.
  const int tries = sm::bus::qos_spec(qos).reliable ? 1 : 20;
  for (int i = 0; i < tries && !got; ++i) {
    sent.header().stamp_ns(0);
    ASSERT_TRUE(ping.write(sent));
    got = pong.take_wait(sm::bus::qos_spec(qos).reliable ? 5000ms : 250ms);
  }
  ASSERT_TRUE(got.has_value()) << "no echo on " << prefix;
  EXPECT_EQ(got->data(), sent.data());
  EXPECT_EQ(got->encoding(), "mono8");
  EXPECT_EQ(got->header().source(), "ping") << "header.source is kept end to end";
  EXPECT_GT(got->header().stamp_ns(), 0u);
}

INSTANTIATE_TEST_SUITE_P(AllPresets, BusPresetTest,
                         ::testing::Values(QosPreset::Sensor, QosPreset::State, QosPreset::Command, QosPreset::BulkImage,
                                           QosPreset::Telemetry),
                         [](const auto& info) { return std::string(sm::bus::to_string(info.param)); });

TEST_F(BusTest, WriterStampsHeaderWithIncreasingSequenceNumbers) {
  sm::bus::Participant p({domain_, "stamper", ""});
  sm::bus::Writer<sm::TelemetryPoint> w(p, "sm/test/stamp", QosPreset::Telemetry, "my_component");
  sm::bus::Reader<sm::TelemetryPoint> r(p, "sm/test/stamp", QosPreset::Telemetry);
  ASSERT_TRUE(w.wait_for_match(1, 5s));
  sm::TelemetryPoint a, b;
  ASSERT_TRUE(w.write(a));
  ASSERT_TRUE(w.write(b));
  auto ra = r.take_wait(5s), rb = r.take_wait(5s);
  ASSERT_TRUE(ra && rb);
  EXPECT_EQ(ra->header().seq(), 1u);
  EXPECT_EQ(rb->header().seq(), 2u);
  EXPECT_EQ(ra->header().source(), "my_component");
  EXPECT_LE(ra->header().stamp_ns(), rb->header().stamp_ns());
}

TEST_F(BusTest, StatePresetGivesALateJoinerTheLastValueOnly) {
  sm::bus::Participant writer_side({domain_, "state-writer", ""});
  sm::bus::Writer<sm::EpisodeStatus> w(writer_side, "sm/test/state", QosPreset::State);
  for (unsigned step : {1u, 2u, 3u}) {
    sm::EpisodeStatus s;
    s.step(step);
    ASSERT_TRUE(w.write(s));
  }
  sm::bus::Participant reader_side({domain_, "state-reader", ""});
  sm::bus::Reader<sm::EpisodeStatus> r(reader_side, "sm/test/state", QosPreset::State);
  auto got = r.take_wait(10s);
  ASSERT_TRUE(got.has_value()) << "late joiner got no value";
  EXPECT_EQ(got->step(), 3u);
  EXPECT_FALSE(r.take_wait(300ms).has_value()) << "keep-last 1: only the newest value is replayed";
}

TEST_F(BusTest, CommandPresetDoesNotReplayToLateJoiners) {
  sm::bus::Participant a({domain_, "cmd-writer", ""});
  sm::bus::Writer<sm::Command> w(a, "sm/test/cmd", QosPreset::Command);
  sm::Command c;
  c.name("old");
  ASSERT_TRUE(w.write(c));
  sm::bus::Participant b({domain_, "cmd-reader", ""});
  sm::bus::Reader<sm::Command> r(b, "sm/test/cmd", QosPreset::Command);
  ASSERT_TRUE(w.wait_for_match(1, 10s));
  c.name("new");
  c.header().stamp_ns(0);
  ASSERT_TRUE(w.write(c));
  auto got = r.take_wait(5s);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->name(), "new") << "a command written before the reader existed must not reach it";
}

TEST_F(BusTest, SixMebibyteSampleArrivesIntactFromAnotherProcess) {
  auto echo = start_echo("sm/test/big", QosPreset::BulkImage);
  sm::bus::Participant p({domain_, "big", ""});
  sm::bus::Writer<sm::Image> ping(p, "sm/test/big/ping", QosPreset::BulkImage);
  sm::bus::Reader<sm::Image> pong(p, "sm/test/big/pong", QosPreset::BulkImage);
  ASSERT_TRUE(ping.wait_for_match(1, 10s));
  ASSERT_TRUE(pong.wait_for_match(1, 10s));
  ASSERT_TRUE(echo->wait_for_output("ready", 10s)) << echo->output();
  const std::size_t size = 6u * 1024 * 1024;
  sm::Image sent = make_image(size, 42);
  ASSERT_TRUE(ping.write(sent));
  auto got = pong.take_wait(15s);
  ASSERT_TRUE(got.has_value()) << "6 MiB sample did not come back";
  ASSERT_EQ(got->data().size(), size);
  EXPECT_TRUE(got->data() == sent.data()) << "payload corrupted";
}

TEST_F(BusTest, RequestReplyMatchesRepliesByCorrelationId) {
  sm::bus::Participant server_side({domain_, "server", ""});
  sm::bus::Server<sm::ToolRequest, sm::ToolReply> server(server_side, "sm/test/tool", [](const sm::ToolRequest& req, auto reply) {
    sm::ToolReply r;
    r.responder("server");
    r.mcp_json("echo:" + req.mcp_json());
    reply(r);
  });
  sm::bus::Participant client_side({domain_, "client", ""});
  sm::bus::Client<sm::ToolRequest, sm::ToolReply> client(client_side, "sm/test/tool");
  ASSERT_TRUE(client.wait_for_service(10s));
  for (int i = 0; i < 5; ++i) {
    sm::ToolRequest req;
    req.mcp_json("call " + std::to_string(i));
    auto rep = client.call(req, 5s);
    ASSERT_TRUE(rep.has_value()) << "call " << i;
    EXPECT_EQ(rep->mcp_json(), "echo:call " + std::to_string(i));
  }
}

TEST_F(BusTest, RequestTimesOutWhenTheServerNeverReplies) {
  sm::bus::Participant server_side({domain_, "silent-server", ""});
  std::atomic<int> seen{0};
  sm::bus::Server<sm::ToolRequest, sm::ToolReply> server(server_side, "sm/test/silent", [&](const sm::ToolRequest&, auto) { ++seen; });
  sm::bus::Participant client_side({domain_, "client", ""});
  sm::bus::Client<sm::ToolRequest, sm::ToolReply> client(client_side, "sm/test/silent");
  ASSERT_TRUE(client.wait_for_service(10s));
  auto t0 = std::chrono::steady_clock::now();
  auto rep = client.call(sm::ToolRequest{}, 400ms);
  auto waited = std::chrono::steady_clock::now() - t0;
  EXPECT_FALSE(rep.has_value());
  EXPECT_GE(waited, 400ms);
  EXPECT_LT(waited, 3s);
  EXPECT_EQ(seen.load(), 1) << "the request reached the server";
}

TEST_F(BusTest, RequestWithoutAnyServerTimesOut) {
  sm::bus::Participant client_side({domain_, "lonely", ""});
  sm::bus::Client<sm::ToolRequest, sm::ToolReply> client(client_side, "sm/test/nobody");
  EXPECT_FALSE(client.wait_for_service(200ms));
  EXPECT_FALSE(client.call(sm::ToolRequest{}, 200ms).has_value());
}

// Discovery is not symmetric: the client's writer may match a server's reader before that reader
// matches the writer, and a volatile request written then is lost. Here the first copy is written
// before any server exists (a spy on the request topic sees it); the client's repeat reaches the
// server that starts after it, and the call is answered once. Without the repeat it timed out.
TEST_F(BusTest, ARequestLostBeforeTheServerMatchedIsSentAgainAndAnsweredOnce) {
  sm::bus::Participant client_side({domain_, "early-client", ""});
  sm::bus::Client<sm::ToolRequest, sm::ToolReply> client(client_side, "sm/test/late");
  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::uint64_t> copies;  // the correlation id of each copy the spy saw
  sm::bus::Participant spy_side({domain_, "spy", ""});
  sm::bus::Reader<sm::ToolRequest> spy(spy_side, "sm/test/late/request", sm::bus::request_qos(), [&](const sm::ToolRequest& r) {
    std::lock_guard<std::mutex> lock(mu);
    copies.push_back(r.correlation_id());
    cv.notify_all();
  });
  ASSERT_TRUE(spy.wait_for_match(1, 10s));
  std::atomic<int> handled{0};
  std::unique_ptr<sm::bus::Participant> server_side;
  std::unique_ptr<sm::bus::Server<sm::ToolRequest, sm::ToolReply>> server;
  std::thread late([&] {  // the server starts only once the first copy is out
    std::unique_lock<std::mutex> lock(mu);
    if (!cv.wait_for(lock, 10s, [&] { return !copies.empty(); })) return;
    lock.unlock();
    server_side = std::make_unique<sm::bus::Participant>(sm::bus::ParticipantOptions{domain_, "late-server", ""});
    server = std::make_unique<sm::bus::Server<sm::ToolRequest, sm::ToolReply>>(*server_side, "sm/test/late",
                                                                               [&](const sm::ToolRequest& req, auto reply) {
                                                                                 ++handled;
                                                                                 sm::ToolReply r;
                                                                                 r.mcp_json("late:" + req.mcp_json());
                                                                                 reply(r);
                                                                               });
  });
  sm::ToolRequest req;
  req.mcp_json("ping");
  auto rep = client.call(req, 20s);
  late.join();
  ASSERT_TRUE(rep.has_value()) << "the request written before the server existed was never answered";
  EXPECT_EQ(rep->mcp_json(), "late:ping");
  EXPECT_EQ(handled.load(), 1) << "the repeats were handled as new requests";
  std::lock_guard<std::mutex> lock(mu);
  ASSERT_GE(copies.size(), 2u) << "the client did not send the request again";
  for (auto id : copies) EXPECT_EQ(id, copies.front()) << "a repeat must keep the correlation id";
}

// The server handles a (requester, correlation id) once: repeats of an answered request get the same
// reply again and never reach the handler a second time.
TEST_F(BusTest, AServerHandlesARepeatedRequestOnceAndAnswersEveryCopy) {
  sm::bus::Participant server_side({domain_, "server", ""});
  std::atomic<int> handled{0};
  sm::bus::Server<sm::ToolRequest, sm::ToolReply> server(server_side, "sm/test/once", [&](const sm::ToolRequest&, auto reply) {
    sm::ToolReply r;
    r.mcp_json("call " + std::to_string(++handled));
    reply(r);
  });
  sm::bus::Participant raw_side({domain_, "raw", ""});
  sm::bus::Writer<sm::ToolRequest> requests(raw_side, "sm/test/once/request", sm::bus::request_qos());
  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::string> replies;
  sm::bus::Reader<sm::ToolReply> reply_reader(raw_side, "sm/test/once/reply", sm::bus::reply_qos(), [&](const sm::ToolReply& r) {
    std::lock_guard<std::mutex> lock(mu);
    if (r.correlation_id() == 77) replies.push_back(r.mcp_json());
    cv.notify_all();
  });
  ASSERT_TRUE(requests.wait_for_match(1, 10s));
  ASSERT_TRUE(reply_reader.wait_for_match(1, 10s));
  for (int i = 0; i < 3; ++i) {
    sm::ToolRequest req;
    req.correlation_id(77);
    req.requester("raw");
    ASSERT_TRUE(requests.write(req));
  }
  std::unique_lock<std::mutex> lock(mu);
  EXPECT_TRUE(cv.wait_for(lock, 10s, [&] { return replies.size() >= 3; })) << replies.size() << " replies";
  EXPECT_EQ(handled.load(), 1);
  for (const auto& r : replies) EXPECT_EQ(r, "call 1");
}

TEST_F(BusTest, TopicWithTwoTypesIsRefused) {
  sm::bus::Participant p({domain_, "typed", ""});
  sm::bus::Writer<sm::Image> w(p, "sm/test/typed", QosPreset::Telemetry);
  EXPECT_THROW((sm::bus::Writer<sm::Lidar>(p, "sm/test/typed", QosPreset::Telemetry)), sm::bus::Error);
}

}  // namespace
