// Reading a whole file into memory with a bound on its size, for every program that reads one:
// a file that grows past the bound, a pipe that never ends or a device is refused, not swallowed.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "emotion/status.h"

namespace emotion {

// Reads all of `path` if it holds at most `limit` bytes. Works on pipes and FIFOs as well as
// regular files, and never holds more than limit + 1 bytes. Errors name the path:
// kNotFound when it does not exist, kInvalidArgument when it is a directory or larger than
// `limit`, kIo when it cannot be opened or read (with the system's reason).
Result<std::string> ReadFileAtMost(const std::string& path, std::size_t limit);

// The same for a descriptor that is already open (standard input, for one); `name` is what the
// errors call it. The descriptor is read to its end and left open.
Result<std::string> ReadDescriptorAtMost(int fd, std::string_view name, std::size_t limit);

}  // namespace emotion
