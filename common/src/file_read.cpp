#include "emotion/file_read.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace emotion {
namespace {

constexpr std::size_t kChunkBytes = 64 * 1024;

std::string TooLarge(std::string_view name, std::size_t limit) {
  return std::string(name) + ": larger than " + std::to_string(limit) +
         " bytes, the most read from it";
}

}  // namespace

Result<std::string> ReadDescriptorAtMost(int fd, std::string_view name, std::size_t limit) {
  std::string bytes;
  // A regular file says its size: hold it at once, so that growing never doubles past it.
  struct stat st {};
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
    bytes.reserve(std::min(static_cast<std::size_t>(st.st_size), limit) + 1);
  }
  for (;;) {
    // One byte past the limit tells a file of exactly `limit` bytes from a larger one (written
    // so that a limit of SIZE_MAX does not wrap).
    const std::size_t room = limit - bytes.size();
    std::size_t want = room >= kChunkBytes ? kChunkBytes : room + 1;
    const std::size_t at = bytes.size();
    if (bytes.capacity() > at) want = std::min(want, bytes.capacity() - at);  // no regrowth
    bytes.resize(at + want);
    const ssize_t n = ::read(fd, bytes.data() + at, want);
    if (n < 0) {
      const int err = errno;
      if (err == EINTR) {
        bytes.resize(at);
        continue;
      }
      if (err == EISDIR) return Status::InvalidArgument(std::string(name) + ": is a directory");
      return Status::Io(std::string(name) + ": cannot be read: " + std::strerror(err));
    }
    bytes.resize(at + static_cast<std::size_t>(n));
    if (n == 0) return bytes;
    if (bytes.size() > limit) return Status::InvalidArgument(TooLarge(name, limit));
  }
}

Result<std::string> ReadFileAtMost(const std::string& path, std::size_t limit) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    if (err == ENOENT) return Status::NotFound(path + ": no such file");
    return Status::Io(path + ": cannot be opened: " + std::strerror(err));
  }
  Result<std::string> bytes = ReadDescriptorAtMost(fd, path, limit);
  ::close(fd);
  return bytes;
}

}  // namespace emotion
