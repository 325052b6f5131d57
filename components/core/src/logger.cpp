#include "spacemind/core/logger.hpp"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>

namespace sm {
namespace {
LogLevel initial_threshold() {
  const char* env = std::getenv("SPACEMIND_LOG_LEVEL");
  if (!env) return LogLevel::Info;
  if (!std::strcmp(env, "debug")) return LogLevel::Debug;
  if (!std::strcmp(env, "warn")) return LogLevel::Warn;
  if (!std::strcmp(env, "error")) return LogLevel::Error;
  return LogLevel::Info;
}
std::atomic<int> g_threshold{static_cast<int>(initial_threshold())};
}  // namespace

void Logger::set_threshold(LogLevel level) { g_threshold = static_cast<int>(level); }

void Logger::write(LogLevel level, const std::string& text) const {
  if (static_cast<int>(level) < g_threshold.load()) return;
  static const char kLetters[] = {'D', 'I', 'W', 'E'};
  auto now = std::chrono::system_clock::now();
  std::time_t t = std::chrono::system_clock::to_time_t(now);
  int ms = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char stamp[32];
  std::snprintf(stamp, sizeof stamp, "%02d:%02d:%02d.%03d", tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
  std::string line;
  line.reserve(text.size() + name_.size() + 20);
  line += kLetters[static_cast<int>(level)];
  line += ' ';
  line += stamp;
  line += ' ';
  line += name_;
  line += ": ";
  line += text;
  line += '\n';
  // One write() per line keeps lines from different threads whole.
  const char* p = line.data();
  std::size_t left = line.size();
  while (left > 0) {
    ssize_t n = ::write(STDERR_FILENO, p, left);
    if (n <= 0) break;
    p += n;
    left -= static_cast<std::size_t>(n);
  }
}

}  // namespace sm
