// Turns a --source SPEC into a Source: xsens:PATH[?opts], slimevr[:PORT][?opts], sim[:opts],
// replay:FILE. docs/capture-agent.md, "Sources".
#pragma once

#include <memory>
#include <string>

#include "capture-agent/sources/source.h"

namespace emotion::agent {

// `speed` applies to replay and sim (simulated seconds per real second).
Result<std::unique_ptr<Source>> MakeSource(const std::string& spec, double speed);

}  // namespace emotion::agent
