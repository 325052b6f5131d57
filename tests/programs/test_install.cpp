// An installed tree runs anywhere: `cmake --install` into a temporary prefix, the prefix moved
// elsewhere, and an episode flown from a working directory outside the source tree. Data and
// config are found from the program's own folder (no compile-time paths), or from SPACEMIND_HOME.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "support/test_support.hpp"

using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(sm::test::write_temp_file(".base", "")).parent_path() / name;
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(Install, AnInstalledAndMovedTreeFliesAnEpisodeFromAnyFolder) {
  const fs::path root = fresh_dir("install");
  const fs::path prefix = root / "prefix";
  sm::test::Subprocess install({sm::test::cmake_exe(), "--install", sm::test::binary_dir(), "--prefix", prefix.string()});
  ASSERT_EQ(install.wait_exit(120s), 0) << install.output();
  ASSERT_TRUE(fs::exists(prefix / "bin" / "spacemind"));
  ASSERT_TRUE(fs::exists(prefix / "share" / "spacemind" / "config" / "manifest.json"));
  ASSERT_TRUE(fs::exists(prefix / "share" / "spacemind" / "deployment" / "episode.xml"));
  ASSERT_FALSE(fs::exists(prefix / "share" / "spacemind" / "deployment" / "src")) << "sources are not installed";
  // moved after installing: nothing may point back at the prefix or the source tree
  const fs::path moved = root / "moved";
  fs::rename(prefix, moved);
  const fs::path elsewhere = root / "work";
  fs::create_directories(elsewhere);
  sm::test::Subprocess run({(moved / "bin" / "spacemind").string(), "run", "--domain", std::to_string(sm::test::unique_domain()), "--out",
                            (elsewhere / "episode").string()},
                           {{"SPACEMIND_HOME", ""}}, false, elsewhere.string());
  ASSERT_EQ(run.wait_exit(120s), 0) << run.output();
  EXPECT_NE(run.output().find("OUTCOME: SUCCESS"), std::string::npos) << run.output();
  std::ifstream s(elsewhere / "episode" / "summary.json");
  auto summary = nlohmann::json::parse(s, nullptr, false);
  ASSERT_TRUE(summary.is_object()) << "no summary.json";
  EXPECT_EQ(summary["success"], true);
  std::ifstream log(elsewhere / "episode" / "launch.log");
  const std::string text((std::istreambuf_iterator<char>(log)), {});
  EXPECT_EQ(text.find(sm::test::source_dir()), std::string::npos) << "the installed tree read something from the source tree";
  EXPECT_NE(text.find((moved / "bin").string()), std::string::npos) << "the services run from the moved tree's bin/";
}

TEST(Install, AHomeThatIsNotOneIsRefusedWithWhatToDo) {
  const fs::path empty = fresh_dir("not-a-home");
  sm::test::Subprocess p({sm::test::spacemind_exe(), "prompt"}, {{"SPACEMIND_HOME", empty.string()}});
  EXPECT_NE(p.wait_exit(30s), 0);
  EXPECT_NE(p.output().find("SPACEMIND_HOME=" + empty.string() + " does not hold config/manifest.json"), std::string::npos) << p.output();
}
