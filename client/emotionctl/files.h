// Reading and writing whole files for emotionctl, with errors that name the path.
#pragma once

#include <string>

#include "emotion/status.h"

namespace emotion::ctl {

// "-" means standard input / output.
Result<std::string> ReadWholeFile(const std::string& path);
Status WriteWholeFile(const std::string& path, const std::string& content);

}  // namespace emotion::ctl
