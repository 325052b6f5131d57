#include "spacemind/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace sm::files {

bool write_atomic(const std::string& path, std::string_view bytes, std::string* error) {
  namespace fs = std::filesystem;
  auto fail = [&](const std::string& what) {
    if (error) *error = what + ": " + std::strerror(errno);
    return false;
  };
  std::error_code ec;
  const fs::path target(path);
  if (target.has_parent_path()) fs::create_directories(target.parent_path(), ec);
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return fail("cannot create " + tmp);
  std::size_t off = 0;
  while (off < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + off, bytes.size() - off);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      const int saved = errno ? errno : ENOSPC;
      ::close(fd);
      ::unlink(tmp.c_str());
      errno = saved;
      return fail("cannot write " + tmp);
    }
    off += static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0) {
    const int saved = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    errno = saved;
    return fail("cannot fsync " + tmp);
  }
  if (::close(fd) != 0) {
    ::unlink(tmp.c_str());
    return fail("cannot close " + tmp);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int saved = errno;
    ::unlink(tmp.c_str());
    errno = saved;
    return fail("cannot rename " + tmp + " to " + path);
  }
  return true;
}

bool append_whole(const std::string& path, std::string_view record, bool sync, std::string* error) {
  auto fail = [&](const std::string& what, int err) {
    if (error) *error = what + ": " + std::strerror(err);
    errno = err;
    return false;
  };
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return fail("cannot open " + path, errno);
  struct stat st {};
  const off_t before = ::fstat(fd, &st) == 0 ? st.st_size : -1;
  std::size_t off = 0;
  int err = 0;
  while (off < record.size()) {
    const ssize_t w = ::write(fd, record.data() + off, record.size() - off);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      err = w < 0 ? errno : ENOSPC;
      break;
    }
    off += static_cast<std::size_t>(w);
  }
  if (!err && sync && ::fsync(fd) != 0) err = errno;
  if (err) {
    // cut the partial record back off (only if nobody appended after it meanwhile)
    if (before >= 0 && ::fstat(fd, &st) == 0 && st.st_size == before + static_cast<off_t>(off)) {
      const int cut = ::ftruncate(fd, before);
      (void)cut;
    }
    ::close(fd);
    return fail("cannot append to " + path + (off ? " (the partial record was cut back off)" : ""), err);
  }
  if (::close(fd) != 0) return fail("cannot close " + path, errno);
  return true;
}

}  // namespace sm::files
