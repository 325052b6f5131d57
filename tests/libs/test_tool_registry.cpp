// Tool registry, argument validation, MCP result shape, profiles and the built-in tools.
#include <gtest/gtest.h>

#include "spacemind/tools/builtin_tools.hpp"
#include "spacemind/tools/mcp_server.hpp"
#include "spacemind/tools/tool_registry.hpp"
#include "support/test_support.hpp"

using namespace sm::tools;

namespace {

const json kMotionSchema = {{"type", "object"},
                            {"properties",
                             {{"dx", {{"type", "number"}}},
                              {"dy", {{"type", "number"}}},
                              {"steps", {{"type", "integer"}, {"minimum", 1}, {"maximum", 10}, {"default", 1}}},
                              {"mode", {{"type", "string"}, {"enum", {"fine", "coarse"}}}}}},
                            {"required", {"dx", "dy"}},
                            {"additionalProperties", false}};

TEST(ToolArguments, ValidArgumentsPassAndDefaultsAreFilled) {
  json filled;
  EXPECT_EQ(validate_arguments(kMotionSchema, {{"dx", 1.5}, {"dy", -2}}, &filled), "");
  EXPECT_EQ(filled["steps"], 1);
}

TEST(ToolArguments, EachBadArgumentIsNamed) {
  struct Case {
    json args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{{"dx", 1}}, "missing required argument 'dy'"},
      {{{"dx", "far"}, {"dy", 0}}, "argument 'dx' must be a finite number, got \"far\""},
      {{{"dx", 1}, {"dy", 0}, {"dz", 3}}, "unknown argument 'dz' (arguments: dx, dy, mode, steps)"},
      {{{"dx", 1}, {"dy", 0}, {"steps", 1.5}}, "argument 'steps' must be an integer, got 1.5"},
      {{{"dx", 1}, {"dy", 0}, {"steps", 11}}, "argument 'steps' must be <= 10, got 11"},
      {{{"dx", 1}, {"dy", 0}, {"mode", "wild"}}, "argument 'mode' must be one of [\"fine\",\"coarse\"], got \"wild\""},
      {json::array({1, 2}), "arguments must be a JSON object"},
  };
  for (const auto& c : cases) {
    json filled;
    const std::string err = validate_arguments(kMotionSchema, c.args, &filled);
    EXPECT_NE(err.find(c.message), std::string::npos) << "got: " << err << " for " << c.args.dump();
  }
}

TEST(ToolArguments, NonFiniteNumbersAreRefused) {
  json filled;
  json args = {{"dx", std::nan("")}, {"dy", 0}};
  EXPECT_NE(validate_arguments(kMotionSchema, args, &filled).find("argument 'dx' must be a finite number"), std::string::npos);
  args["dx"] = std::numeric_limits<double>::infinity();
  EXPECT_NE(validate_arguments(kMotionSchema, args, &filled), "");
}

TEST(ToolRegistryTest, CallsValidateFirstAndHandlerErrorsBecomeIsError) {
  ToolRegistry reg;
  int runs = 0;
  reg.add(ToolSpec{"move", "", "moves", kMotionSchema, nullptr, [&](const json& a) {
                     ++runs;
                     if (a["dx"].get<double>() > 100) throw std::runtime_error("too far");
                     return ToolResult::text("ok");
                   }});
  EXPECT_THROW(reg.add(ToolSpec{"move", "", "", kMotionSchema, nullptr, {}}), std::logic_error);
  auto bad = reg.call("move", {{"dx", "x"}, {"dy", 0}});
  EXPECT_TRUE(bad.is_error);
  EXPECT_EQ(runs, 0) << "the handler never sees invalid arguments";
  auto thrown = reg.call("move", {{"dx", 1000}, {"dy", 0}});
  EXPECT_TRUE(thrown.is_error);
  EXPECT_NE(thrown.content[0]["text"].get<std::string>().find("too far"), std::string::npos);
  auto ok = reg.call("move", {{"dx", 1}, {"dy", 0}}).to_mcp();
  EXPECT_EQ(ok["content"][0]["type"], "text");
  EXPECT_EQ(ok["isError"], false);
  EXPECT_TRUE(reg.call("nope", json::object()).is_error);
}

TEST(ToolResultShape, ImagesAreMcpImageContentWithAMimeType) {
  ToolResult r = ToolResult::text("crop 10x10", {{"width", 10}});
  r.add_image("iVBORw0KGgo=", "image/png");
  json j = r.to_mcp();
  ASSERT_EQ(j["content"].size(), 2u);
  EXPECT_EQ(j["content"][1]["type"], "image");
  EXPECT_EQ(j["content"][1]["mimeType"], "image/png");
  EXPECT_EQ(j["structuredContent"]["width"], 10);
}

TEST(ToolProfilesTest, ShippedProfilesLoadWithExplicitLidarFlags) {
  const std::vector<std::string> known = {"set_position", "set_attitude",   "terminate_navigation", "set_exposure",
                                          "lidar_info",   "image_bright",   "part_segmentation",    "image_crop",
                                          "image_zoom",   "knowledge_base", "execute_code"};
  auto p = ToolProfiles::load(default_tool_profiles_file(), known);
  for (const char* name :
       {"oracle_full", "hybrid_nav", "hybrid_nav_with_code", "vision_only", "ablation_minimal", "lab_nav_minimal", "lab_nav_with_code"})
    EXPECT_NE(p.find(name), nullptr) << name;
  EXPECT_EQ(p.default_profile(), "hybrid_nav");
  EXPECT_TRUE(p.find("hybrid_nav")->passive_lidar_text);
  EXPECT_FALSE(p.find("vision_only")->passive_lidar_text);
  EXPECT_TRUE(p.find("hybrid_nav_with_code")->code_guidance);
  EXPECT_FALSE(p.find("hybrid_nav")->allows("execute_code"));
  EXPECT_TRUE(p.find("lab_nav_with_code")->allows("execute_code"));
  EXPECT_NE(not_allowed_message("execute_code", *p.find("hybrid_nav")).find("is not allowed by tool profile 'hybrid_nav'"),
            std::string::npos);
}

TEST(ToolProfilesTest, VisibleToolsAreRegistryIntersectWhitelist) {
  ToolRegistry reg;
  add_terminate_navigation(reg);
  add_execute_code(reg);
  auto p = ToolProfiles::load(default_tool_profiles_file(), {});
  auto vis = p.visible(reg, *p.find("lab_nav_minimal"));
  ASSERT_EQ(vis.size(), 1u);
  EXPECT_EQ(vis[0]->name, "terminate_navigation");
  EXPECT_EQ(p.visible(reg, *p.find("lab_nav_with_code")).size(), 2u);
}

TEST(ToolProfilesTest, BadProfileFilesAreRefusedWithTheReason) {
  auto no_flag = sm::test::write_temp_file("p1.json", R"({"default_profile":"a","profiles":{"a":{"allowed_tools":[]}}})");
  try {
    ToolProfiles::load(no_flag, {});
    FAIL();
  } catch (const std::runtime_error& e) { EXPECT_NE(std::string(e.what()).find("passive_lidar_text"), std::string::npos) << e.what(); }
  auto unknown = sm::test::write_temp_file(
      "p2.json", R"({"default_profile":"a","profiles":{"a":{"allowed_tools":["fly"],"passive_lidar_text":false}}})");
  EXPECT_THROW(ToolProfiles::load(unknown, {"set_position"}), std::runtime_error);
  auto guidance = sm::test::write_temp_file(
      "p3.json", R"({"default_profile":"a","profiles":{"a":{"allowed_tools":[],"passive_lidar_text":false,"code_guidance":true}}})");
  EXPECT_THROW(ToolProfiles::load(guidance, {}), std::runtime_error);
}

TEST(BuiltinTools, ExecuteCodeReturnsValueAndRefusesOtherRuntimes) {
  ToolRegistry reg;
  add_execute_code(reg);
  auto r = reg.call("execute_code", {{"code", "local r = 10\nreturn 2 * r * math.tan(math.rad(25))"}});
  ASSERT_FALSE(r.is_error) << r.content.dump();
  EXPECT_NEAR(std::stod(r.structured["value"].get<std::string>()), 9.326, 1e-3);
  auto py = reg.call("execute_code", {{"code", "print(1)"}, {"runtime", "python"}});
  EXPECT_TRUE(py.is_error);
  EXPECT_NE(py.content[0]["text"].get<std::string>().find("runtime"), std::string::npos);
  auto esc = reg.call("execute_code", {{"code", "return os.execute('rm -rf /')"}});
  EXPECT_TRUE(esc.is_error);
  EXPECT_NE(esc.structured["error"].get<std::string>().find("nil"), std::string::npos);
}

TEST(BuiltinTools, TerminateNavigationEchoesTheReason) {
  ToolRegistry reg;
  add_terminate_navigation(reg);
  auto r = reg.call("terminate_navigation", json::object());
  EXPECT_EQ(r.content[0]["text"], "Navigation terminated. Reason: Task completed");
  EXPECT_EQ(r.structured["terminated"], true);
}

}  // namespace

// Found by fuzzing (fuzz/regressions/mcp/deeply-nested-id): a message nesting 150000 arrays ended the
// MCP server on a stack overflow (json values copy, print and free themselves recursively). Such a
// message is now refused before it is parsed, with a JSON-RPC error.
TEST(McpSessionTest, DeeplyNestedMessagesAreRefusedBeforeParsing) {
  McpSession session([](const json&, bool*) { return json::object(); });
  const auto nested = [](int n) {
    return "{\"jsonrpc\":\"2.0\",\"id\":" + std::string(n, '[') + std::string(n, ']') + ",\"method\":\"ping\"}";
  };
  auto deep = session.handle_text(nested(150000));
  ASSERT_TRUE(deep);
  EXPECT_EQ((*deep)["error"]["code"], -32600);
  EXPECT_NE((*deep)["error"]["message"].get<std::string>().find("nested deeper than 64 levels"), std::string::npos) << deep->dump();
  auto ok = session.handle_text(nested(kMaxMessageDepth - 1));  // with the message's own object: 64 levels
  ASSERT_TRUE(ok);
  EXPECT_TRUE(ok->contains("result")) << ok->dump().substr(0, 200);
  auto in_string = session.handle_text("{\"jsonrpc\":\"2.0\",\"id\":\"" + std::string(1000, '[') + "\",\"method\":\"ping\"}");
  ASSERT_TRUE(in_string);
  EXPECT_TRUE(in_string->contains("result")) << "brackets inside strings do not nest";
  EXPECT_EQ(session.handle_text("{\"jsonrpc\":")->at("error")["code"], -32700);
}
