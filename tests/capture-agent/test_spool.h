// A spool for tests that feed it frames themselves, in a temporary folder.
#pragma once

#include <catch2/catch.hpp>

#include "capture-agent/upload/spool.h"

namespace emotion::agent::testing {

inline std::unique_ptr<Spool> OpenTestSpool(const std::string& path) {
  TakeInfo info;
  info.routine = "sun-salutation";
  Result<std::unique_ptr<Spool>> spool = Spool::Open(path, info);
  REQUIRE(spool.ok());
  return std::move(*spool);
}

}  // namespace emotion::agent::testing
