#include "spacemind/vlm/trace.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>

#include "spacemind/atomic_file.hpp"
#include "spacemind/codec/hash.hpp"
#include "spacemind/record/episode_record.hpp"

namespace sm::vlm {

namespace fs = std::filesystem;

std::atomic<bool> g_trace_warned{false};  // one message per spell of failed appends

TraceWriter::TraceWriter(std::string dir) : dir_(std::move(dir)) {
  fs::create_directories(fs::path(dir_) / "images");
  file_ = (fs::path(dir_) / record::kTraceFile).string();
}

std::string TraceWriter::store_image(const Image& image) {
  std::string mime = image.mime.empty() ? detect_mime(image.bytes) : image.mime;
  std::string ext = mime == "image/png"    ? "png"
                    : mime == "image/jpeg" ? "jpg"
                    : mime == "image/gif"  ? "gif"
                    : mime == "image/webp" ? "webp"
                                           : "bin";
  std::string rel = "images/" + codec::fnv1a_hex(image.bytes) + "." + ext;
  fs::path full = fs::path(dir_) / rel;
  std::lock_guard<std::mutex> lock(mu_);
  if (!fs::exists(full)) {
    // temp + fsync + rename: a reader never sees a half-written image
    fs::path tmp = full;
    tmp += ".tmp";
    int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd >= 0) {
      std::size_t off = 0;
      while (off < image.bytes.size()) {
        ssize_t w = ::write(fd, image.bytes.data() + off, image.bytes.size() - off);
        if (w <= 0) break;
        off += static_cast<std::size_t>(w);
      }
      ::close(fd);  // rename makes it appear whole; see append() for why there is no fsync
      if (off == image.bytes.size())
        fs::rename(tmp, full);
      else
        fs::remove(tmp);
    }
  }
  return rel;
}

void TraceWriter::append(const json& line) {
  std::lock_guard<std::mutex> lock(mu_);
  // one O_APPEND write per line: lines never interleave; on a full disk the partial line is cut back
  // off, so the file never ends torn. No fsync per line (it cost up to 40 ms): a crash can lose the
  // tail, never earlier lines.
  std::string err;
  if (!record::append_line(file_, line, false, &err)) {
    if (!g_trace_warned.exchange(true)) std::fprintf(stderr, "trace: %s (later trace lines are lost while this lasts)\n", err.c_str());
  } else {
    g_trace_warned = false;
  }
}

}  // namespace sm::vlm
