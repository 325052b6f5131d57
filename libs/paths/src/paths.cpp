#include "spacemind/paths.hpp"

#include <unistd.h>

#include <climits>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <stdexcept>

namespace sm::paths {

namespace fs = std::filesystem;

namespace {

bool is_home(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p / "config" / "manifest.json", ec);
}

std::string resolve_home() {
  if (const char* env = std::getenv("SPACEMIND_HOME"); env && *env) {
    if (!is_home(env))
      throw std::runtime_error(std::string("SPACEMIND_HOME=") + env +
                               " does not hold config/manifest.json (unset it, or point it at a SpaceMind home)");
    return fs::absolute(env).lexically_normal().string();
  }
  const fs::path candidate = fs::path(program_dir()) / ".." / "share" / "spacemind";
  if (is_home(candidate)) return fs::weakly_canonical(candidate).string();
  throw std::runtime_error("cannot find the SpaceMind home: " + candidate.lexically_normal().string() +
                           " holds no config/manifest.json; set SPACEMIND_HOME to the folder with config/, skills/ and deployment/");
}

}  // namespace

const std::string& program_dir() {
  static const std::string dir = [] {
    char buf[PATH_MAX];
    const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
    if (n <= 0) return fs::current_path().string();
    buf[n] = '\0';
    return fs::path(buf).parent_path().string();
  }();
  return dir;
}

const std::string& home() {
  static std::once_flag once;
  static std::string value;
  std::call_once(once, [] { value = resolve_home(); });  // an exception leaves it unset: the next call tries again
  return value;
}

std::string config_file(const std::string& relative) { return home() + "/config/" + relative; }
std::string skills_dir() { return home() + "/skills"; }
std::string deployment_dir() { return home() + "/deployment"; }
std::string profiles_dir() { return home() + "/deployment/profiles"; }
std::string or_default(const std::string& value, const std::string& relative_default) {
  return value.empty() ? home() + "/" + relative_default : value;
}

}  // namespace sm::paths
