// Line-oriented logger: "<L> <hh:mm:ss.mmm> <name>: <text>" on stderr, one write per line, thread-safe.
// The launcher adds a "[process]" prefix when it forwards the line.
#pragma once

#include <sstream>
#include <string>

namespace sm {

enum class LogLevel { Debug = 0, Info = 1, Warn = 2, Error = 3 };

class Logger {
 public:
  explicit Logger(std::string name = "spacemind") : name_(std::move(name)) {}
  void debug(const std::string& text) const { write(LogLevel::Debug, text); }
  void info(const std::string& text) const { write(LogLevel::Info, text); }
  void warn(const std::string& text) const { write(LogLevel::Warn, text); }
  void error(const std::string& text) const { write(LogLevel::Error, text); }
  void write(LogLevel level, const std::string& text) const;
  const std::string& name() const { return name_; }

  // Global threshold; SPACEMIND_LOG_LEVEL=debug|info|warn|error sets it at start-up.
  static void set_threshold(LogLevel level);

 private:
  std::string name_;
};

}  // namespace sm
