// Source specs and their options: "head?key=value&key=value" (xsens) or "head:key=value,key=value"
// (sim). Shared parsing so every source refuses a bad option the same way.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "emotion/status.h"

namespace emotion::agent {

struct SpecOptions {
  std::string head;                                          // before the first `separator`
  std::vector<std::pair<std::string, std::string>> options;  // in order; a bare word has ""
};

// Splits `spec` at the first `separator`, then the rest at `delimiter` into key=value pairs.
// Fails on an empty key or more than 64 options.
Result<SpecOptions> ParseSpecOptions(const std::string& spec, char separator, char delimiter);

// A whole decimal integer, or an error naming the option: "baud=fast is not a number".
Result<long> ParseIntOption(const std::string& key, const std::string& value);
// A finite decimal number.
Result<double> ParseDoubleOption(const std::string& key, const std::string& value);

}  // namespace emotion::agent
