// emotion-client's top level: opens the source the options name, then either renders one frame
// offscreen (headless screenshot, spoken prompts into a WAV), measures frame times (bench), or
// runs the interactive window. Returns the process exit code.
#pragma once

#include "app/options.h"

namespace emotion::render {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

int RunClient(const ClientOptions& options);

}  // namespace emotion::render
