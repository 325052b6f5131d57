// The component READMEs embed the tables generated from each type's ComponentInfo (ports, params,
// commands, events, telemetry); this fails when a README and the code differ, and when a
// registered type has no README block. Fix: scripts/update-component-docs.sh.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "spacemind/core/docs.hpp"
#include "spacemind/core/registry.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;

namespace {

// The generated block for `type` in a README's text (markers included), or nullopt.
std::optional<std::string> readme_block(const std::string& text, const std::string& type) {
  const std::string begin = sm::docs_begin_marker(type);
  const auto a = text.find(begin + "\n");
  if (a == std::string::npos) return std::nullopt;
  const auto b = text.find(sm::docs_end_marker() + "\n", a);
  if (b == std::string::npos) return std::nullopt;
  return text.substr(a, b + sm::docs_end_marker().size() + 1 - a);
}

std::map<std::string, std::string> readmes() {
  std::map<std::string, std::string> out;
  for (const char* dir : {"components", "gateway_redis", "gateway_ros2"})
    for (const auto& e : fs::recursive_directory_iterator(fs::path(sm::test::source_dir()) / dir))
      if (e.path().filename() == "README.md") {
        std::ifstream in(e.path());
        out[e.path().string()] = std::string((std::istreambuf_iterator<char>(in)), {});
      }
  return out;
}

}  // namespace

TEST(ComponentDocs, EveryReadmeEmbedsItsComponentsTablesAsTheCodeDeclaresThem) {
  const auto files = readmes();
  ASSERT_FALSE(files.empty());
  for (const auto& type : sm::Registry::instance().types()) {
    if (type.rfind("test.", 0) == 0) continue;  // types the tests register themselves
    const auto& info = sm::Registry::instance().find(type)->info;
    std::vector<std::string> holders;
    for (const auto& [path, text] : files) {
      auto block = readme_block(text, type);
      if (!block) continue;
      holders.push_back(path);
      EXPECT_EQ(*block, sm::component_markdown(info))
          << path << " documents " << type << " differently from its ComponentInfo: run scripts/update-component-docs.sh";
    }
    EXPECT_EQ(holders.size(), 1u) << type << " must be documented by exactly one README (found " << holders.size() << ")";
  }
}

TEST(ComponentDocs, AStaleBlockIsSeenAsDifferent) {
  const auto& info = sm::Registry::instance().find("control.Control")->info;
  std::string readme = "# control\n\n" + sm::component_markdown(info) + "\nmore text\n";
  ASSERT_EQ(readme_block(readme, "control.Control"), sm::component_markdown(info));
  const auto at = readme.find("| `keep_out_m` | double | `1` |");
  ASSERT_NE(at, std::string::npos) << "the params table shows each default";
  readme.replace(at, 30, "| `keep_out_m` | double | `2` |");
  EXPECT_NE(readme_block(readme, "control.Control"), sm::component_markdown(info)) << "a changed default must show as drift";
}

TEST(ComponentDocs, EveryDeclaredPortAndEventSaysWhatItIsFor) {
  // (A port a component creates without declaring it is refused at configure time, so every
  // component test also checks the declarations are complete.)
  for (const auto& type : sm::Registry::instance().types()) {
    const auto& info = sm::Registry::instance().find(type)->info;
    for (const auto& p : info.ports) {
      EXPECT_FALSE(p.topic.empty()) << type;
      EXPECT_FALSE(p.type.empty()) << type << " " << p.topic;
      EXPECT_FALSE(p.description.empty()) << type << " " << p.topic << ": say what the port is for";
    }
    for (const auto& e : info.events) EXPECT_FALSE(e.description.empty()) << type << " event " << e.id;
  }
}
