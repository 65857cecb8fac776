// Reading and writing whole files for emotionctl, with errors that name the path.
#pragma once

#include <cstddef>
#include <string>

#include "emotion/status.h"

namespace emotion::ctl {

// The most read from a file that holds a password, from a take sent to a server (the server's
// own bound, 8 MiB by default, may be raised by its operator), and from a file to import (the
// bound of the largest format, OpenSense's).
inline constexpr std::size_t kMaxSecretFileBytes = 4096;
inline constexpr std::size_t kMaxUploadTakeBytes = std::size_t{64} << 20;
inline constexpr std::size_t kMaxImportFileBytes = std::size_t{512} << 20;

// "-" means standard input / output. A file (or input) larger than `limit` bytes is refused
// without being read past the limit (emotion/file_read.h).
Result<std::string> ReadWholeFile(const std::string& path, std::size_t limit);
Status WriteWholeFile(const std::string& path, const std::string& content);

}  // namespace emotion::ctl
