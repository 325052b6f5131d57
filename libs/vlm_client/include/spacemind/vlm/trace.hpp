// The model-call trace: one JSONL line per call, images stored once by content hash.
#pragma once

#include <mutex>
#include <string>

#include <nlohmann/json.hpp>

#include "spacemind/vlm/image.hpp"

namespace sm::vlm {

using nlohmann::json;

// Appends one JSON object per call to <dir>/trace.jsonl (one write(2) per line, O_APPEND).
// Images are written once to <dir>/images/<hash>.<ext> and referenced by path.
class TraceWriter {
 public:
  explicit TraceWriter(std::string dir);
  void append(const json& line);
  std::string store_image(const Image& image);  // relative path
  const std::string& dir() const { return dir_; }
  const std::string& file() const { return file_; }

 private:
  std::mutex mu_;
  std::string dir_, file_;
};

}  // namespace sm::vlm
