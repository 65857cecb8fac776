// What the daemons' main() share beside their flags (ops/flags.h): the stop signals, taken by
// one thread in order, and the port file a test or a service manager reads the bound port from.
#pragma once

#include <csignal>
#include <string>

#include "emotion/status.h"

namespace emotion::ops {

// Blocks SIGTERM and SIGINT in this thread, and so in every thread started after it (gRPC's and
// Asio's among them), so that they reach WaitForStopSignal instead of ending the process. Call
// first in main(), before any thread starts.
sigset_t BlockStopSignals();
// Waits for one of `signals` and returns its name ("Terminated").
std::string WaitForStopSignal(const sigset_t& signals);

// Writes `port` to `path` whole or not at all (a temporary file beside it, renamed), so a reader
// that sees the file sees the number. The error names the file.
Status WritePortFile(const std::string& path, int port);

}  // namespace emotion::ops
