// A small filesystem of its own for a test, to fill up or make read-only for real: a tmpfs of a
// few megabytes mounted on a folder. Mounting needs root (CAP_SYS_ADMIN); without it Mount says
// why and the test skips. Unmounted when the object goes.
#pragma once

#include <sys/mount.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

namespace emotion::testing {

class SmallFilesystem {
 public:
  // A tmpfs of `bytes` on `folder` (created), or null with *why filled in.
  static std::unique_ptr<SmallFilesystem> Mount(const std::filesystem::path& folder,
                                                std::size_t bytes, std::string* why) {
    std::filesystem::create_directories(folder);
    const std::string options = "size=" + std::to_string(bytes) + ",mode=0755";
    if (mount("emotion-test", folder.c_str(), "tmpfs", 0, options.c_str()) != 0) {
      *why = "cannot mount a tmpfs on " + folder.string() + " (" + std::strerror(errno) +
             "): this test needs root";
      return nullptr;
    }
    return std::unique_ptr<SmallFilesystem>(new SmallFilesystem(folder));
  }
  ~SmallFilesystem() {
    if (umount2(folder_.c_str(), MNT_DETACH) != 0) {
      // Nothing more to do: the folder is removed with the test's TempDir either way.
    }
  }
  SmallFilesystem(const SmallFilesystem&) = delete;
  SmallFilesystem& operator=(const SmallFilesystem&) = delete;

  const std::filesystem::path& folder() const { return folder_; }

  // Writes a file that takes up all the space left: the filesystem is full. Returns its size.
  std::size_t Fill() {
    std::ofstream out(folder_ / "ballast", std::ios::binary);
    const std::vector<char> block(16 * 1024, 'x');
    std::size_t written = 0;
    while (out.write(block.data(), static_cast<std::streamsize>(block.size()))) {
      out.flush();
      if (!out) break;
      written += block.size();
    }
    return written;
  }
  // Gives the space back.
  void Free() { std::filesystem::remove(folder_ / "ballast"); }

  // Remounts read-only (or read-write again); false with *why when the kernel refuses.
  bool SetReadOnly(bool read_only, std::string* why) {
    unsigned long flags = MS_REMOUNT | (read_only ? MS_RDONLY : 0);
    if (mount("emotion-test", folder_.c_str(), "tmpfs", flags, nullptr) != 0) {
      *why = std::string("remount ") + (read_only ? "read-only" : "read-write") + ": " +
             std::strerror(errno);
      return false;
    }
    return true;
  }

 private:
  explicit SmallFilesystem(std::filesystem::path folder) : folder_(std::move(folder)) {}
  std::filesystem::path folder_;
};

}  // namespace emotion::testing
