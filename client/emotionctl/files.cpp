#include "files.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iostream>

#include "emotion/file_read.h"

namespace emotion::ctl {

Result<std::string> ReadWholeFile(const std::string& path, std::size_t limit) {
  if (path != "-") return ReadFileAtMost(path, limit);
  // Through std::cin, not descriptor 0: a name asked for earlier may have left input buffered.
  std::string bytes;
  char chunk[64 * 1024];
  while (std::cin.read(chunk, sizeof chunk) || std::cin.gcount() > 0) {
    bytes.append(chunk, static_cast<std::size_t>(std::cin.gcount()));
    if (bytes.size() > limit) {
      return Status::InvalidArgument("standard input: larger than " + std::to_string(limit) +
                                     " bytes, the most read from it");
    }
  }
  if (std::cin.bad()) return Status::Io("standard input: read failed");
  return bytes;
}

Status WriteWholeFile(const std::string& path, const std::string& content) {
  if (path == "-") {
    std::cout << content;
    std::cout.flush();
    return std::cout ? Status::Ok() : Status::Io("standard output: write failed");
  }
  // Write beside the target and rename, so a failed write never leaves half a file behind.
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return Status::Io(path + ": " + std::strerror(errno));
    out << content;
    out.flush();
    if (!out) return Status::Io(path + ": write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    std::remove(tmp.c_str());
    return Status::Io(path + ": " + err);
  }
  return Status::Ok();
}

}  // namespace emotion::ctl
