// tools.Tools in front of real backends (perception, control, knowledge) on a real bus: profile
// filtering, refusals outside the profile, routing, and profile changes with set_param.
#include <gtest/gtest.h>

#include <optional>
#include <thread>

#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "support/bus_test.hpp"
#include "support/components.hpp"

using namespace std::chrono_literals;
using nlohmann::json;

namespace {

class ToolsComponentTest : public sm::test::BusTest {
 protected:
  void SetUp() override {
    BusTest::SetUp();
    frames_ = writer<sm::FrameNotice>(sm::topics::kFrameNotice, sm::bus::QosPreset::Telemetry);
    lidar_ = writer<sm::Lidar>(sm::topics::kLidar, sm::bus::QosPreset::State);
    // A stand-in backend (as gateway_redis): answers every motion with the notice of a newer frame
    // and its scan (one return far ahead: nothing in the keep-out).
    backend_ = std::make_unique<sm::bus::Reader<sm::PoseChange>>(*world_, sm::topics::kPoseChange, sm::bus::QosPreset::Command,
                                                                 [this](const sm::PoseChange&) {
                                                                   const auto stamp = sm::bus::now_ns();
                                                                   sm::Lidar l;
                                                                   l.xyz({20.0f, 0, 0});
                                                                   l.header().stamp_ns(stamp);
                                                                   lidar_->write(l);
                                                                   sm::FrameNotice f;
                                                                   f.name("frame.png");
                                                                   f.header().stamp_ns(stamp);
                                                                   frames_->write(f);
                                                                 });
    for (auto [type, name] : {std::pair{"perception.Perception", "perception"}, std::pair{"control.Control", "control"},
                              std::pair{"knowledge.Knowledge", "knowledge"}, std::pair{"tools.Tools", "tools"}})
      make(type, name);
    commands_ = std::make_unique<sm::bus::Client<sm::Command, sm::CommandAck>>(*world_, sm::topics::kCommandService);
    client_ = std::make_unique<sm::bus::Client<sm::ToolRequest, sm::ToolReply>>(*world_, sm::topics::kToolService);
    ASSERT_TRUE(client_->wait_for_service(10s));
    ASSERT_TRUE(commands_->wait_for_service(10s));
    ASSERT_TRUE(backend_->wait_for_match(1, 10s));
    ASSERT_TRUE(frames_->wait_for_match(1, 10s)) << "control reads frame notices";
    ASSERT_TRUE(lidar_->wait_for_match(1, 10s));
    sm::Lidar first;  // the world before the first motion
    first.xyz({20.0f, 0, 0});
    lidar_->write(first);
  }
  void TearDown() override {
    client_.reset();
    for (auto it = comps_.rbegin(); it != comps_.rend(); ++it) (*it)->stop();
    comps_.clear();
  }
  void make(const std::string& type, const std::string& name) {
    auto c = sm::test::start_component(*host_, type, name, {}, "flight");
    ASSERT_TRUE(c) << type;
    comps_.push_back(std::move(c));
  }
  json request(const json& body, bool* protocol_error = nullptr) {
    sm::ToolRequest r;
    r.mcp_json(body.dump());
    auto rep = client_->call(r, 20s);
    EXPECT_TRUE(rep.has_value());
    if (protocol_error && rep) *protocol_error = rep->is_error();
    return rep ? json::parse(rep->mcp_json()) : json();
  }
  json call(const std::string& tool, json args = json::object()) {
    return request({{"method", "tools/call"}, {"params", {{"name", tool}, {"arguments", args}}}});
  }
  std::set<std::string> listed() {
    std::set<std::string> names;
    json list = request({{"method", "tools/list"}});
    EXPECT_TRUE(list.contains("tools")) << list.dump().substr(0, 400);
    for (const auto& t : list["tools"]) names.insert(t["name"].get<std::string>());
    return names;
  }
  bool set_profile(const std::string& p) {
    sm::Command c;
    c.target("tools");
    c.name("set_param");
    c.args_json(json{{"name", "tool_profile"}, {"value", p}}.dump());
    auto ack = commands_->call(c, 5s);
    return ack && ack->accepted();
  }

  std::unique_ptr<sm::bus::Writer<sm::FrameNotice>> frames_;
  std::unique_ptr<sm::bus::Writer<sm::Lidar>> lidar_;
  std::unique_ptr<sm::bus::Reader<sm::PoseChange>> backend_;
  std::vector<std::unique_ptr<sm::Component>> comps_;
  std::unique_ptr<sm::bus::Client<sm::Command, sm::CommandAck>> commands_;
  std::unique_ptr<sm::bus::Client<sm::ToolRequest, sm::ToolReply>> client_;
};

TEST_F(ToolsComponentTest, ListShowsTheRegistryIntersectTheProfile) {
  const std::set<std::string> hybrid = {"set_position",   "set_attitude", "terminate_navigation", "image_bright", "part_segmentation",
                                        "knowledge_base", "image_crop",   "image_zoom",           "set_exposure"};
  EXPECT_EQ(listed(), hybrid);
  auto meta = request({{"method", "tools/list"}})["_meta"];
  EXPECT_EQ(meta["profile"], "hybrid_nav");
  EXPECT_EQ(meta["passive_lidar_text"], true);
  ASSERT_TRUE(set_profile("lab_nav_minimal"));
  EXPECT_EQ(listed(), (std::set<std::string>{"set_position", "set_attitude", "terminate_navigation"}));
  EXPECT_FALSE(set_profile("no_such_profile"));
}

TEST_F(ToolsComponentTest, CallsOutsideTheProfileAreRefusedWithTheReason) {
  auto r = call("execute_code", {{"code", "return 1"}});
  EXPECT_EQ(r["isError"], true);
  EXPECT_NE(r["content"][0]["text"].get<std::string>().find("Tool 'execute_code' is not allowed by tool profile 'hybrid_nav'"),
            std::string::npos);
  ASSERT_TRUE(set_profile("hybrid_nav_with_code"));
  auto ok = call("execute_code", {{"code", "return 6 * 7"}});
  EXPECT_EQ(ok["isError"], false);
  EXPECT_EQ(ok["structuredContent"]["value"], "42");
  bool protocol_error = false;
  request({{"method", "tools/call"}, {"params", {{"name", "teleport"}}}}, &protocol_error);
  EXPECT_TRUE(protocol_error) << "unknown tool is a JSON-RPC error";
}

TEST_F(ToolsComponentTest, CallsAreRoutedToTheBackendThatDeclaredTheTool) {
  auto k = call("knowledge_base");
  ASSERT_EQ(k["isError"], false) << k.dump();
  EXPECT_NE(k["content"][0]["text"].get<std::string>().find("CAPSTONE: 12U CubeSat"), std::string::npos);
  auto m = call("set_position", {{"dx", 1.0}, {"dy", 0.0}, {"dz", 0.0}});
  ASSERT_EQ(m["isError"], false) << m.dump();
  EXPECT_NE(m["content"][0]["text"].get<std::string>().find("observation received"), std::string::npos);
  auto bad = call("set_position", {{"dx", 10.0}, {"dy", 0.0}, {"dz", 0.0}});
  EXPECT_EQ(bad["isError"], true) << "control's limits apply behind the tools endpoint";
  auto t = call("terminate_navigation", {{"reason", "held at 2 m"}});
  EXPECT_EQ(t["structuredContent"]["reason"], "held at 2 m");
}

// A script stuck in a C function (Lua's pattern matcher never reaches the instruction hook) is
// stopped at its wall-clock limit in its own process, and other calls, motions included, are
// answered meanwhile.
TEST_F(ToolsComponentTest, AStuckScriptStopsAtItsLimitAndOtherCallsProceedMeanwhile) {
  ASSERT_TRUE(set_profile("hybrid_nav_with_code"));
  sm::bus::Client<sm::ToolRequest, sm::ToolReply> other(*world_, sm::topics::kToolService);
  ASSERT_TRUE(other.wait_for_service(10s));
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<json> script;
  std::thread stuck([&] {
    sm::ToolRequest r;
    r.mcp_json(
        json{{"method", "tools/call"},
             {"params", {{"name", "execute_code"}, {"arguments", {{"code", "return string.find(string.rep('a',250),'.-.-.-.-b')"}}}}}}
            .dump());
    auto rep = other.call(r, 30s);
    if (rep) script = json::parse(rep->mcp_json());
  });
  // while it runs: a motion and a terminate are answered at once
  auto m = call("set_position", {{"dx", 1.0}, {"dy", 0.0}, {"dz", 0.0}});
  auto t = call("terminate_navigation", {{"reason", "meanwhile"}});
  const double meanwhile = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  stuck.join();
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(m["isError"], false) << m.dump();
  EXPECT_EQ(t["structuredContent"]["reason"], "meanwhile");
  EXPECT_LT(meanwhile, 1.9) << "the other calls waited for the script";
  ASSERT_TRUE(script) << "the script's call got no reply";
  EXPECT_EQ((*script)["isError"], true);
  EXPECT_NE((*script)["structuredContent"]["error"].get<std::string>().find("wall-clock limit of 2000 ms exceeded"), std::string::npos)
      << script->dump();
  EXPECT_LT(took, 3.5) << "the 2 s limit held inside a C function (250 characters took > 30 s in-process)";
}

// Malformed requests are answered with a JSON-RPC error; nothing a caller sends kills the endpoint.
TEST_F(ToolsComponentTest, MalformedRequestsGetAnErrorAndTheEndpointCarriesOn) {
  for (const json& body :
       {json{{"method", "tools/call"}, {"params", "not an object"}}, json{{"method", "tools/call"}, {"params", json::array()}},
        json{{"method", "tools/call"}, {"params", {{"name", 42}}}},
        json{{"method", "tools/call"}, {"params", {{"name", "set_position"}, {"arguments", "dx=1"}}}}, json{{"method", 7}},
        json::array({1, 2})}) {
    bool protocol_error = false;
    json r = request(body, &protocol_error);
    EXPECT_TRUE(protocol_error) << body.dump() << " -> " << r.dump();
    EXPECT_TRUE(r.contains("error")) << body.dump() << " -> " << r.dump();
  }
  auto t = call("terminate_navigation", {{"reason", "still here"}});
  EXPECT_EQ(t["structuredContent"]["reason"], "still here");
}

}  // namespace
