#include "capture-agent/sources/spec_options.h"

#include <charconv>
#include <cmath>
#include <cstdlib>

namespace emotion::agent {

Result<SpecOptions> ParseSpecOptions(const std::string& spec, char separator, char delimiter) {
  SpecOptions out;
  const std::size_t sep = spec.find(separator);
  out.head = spec.substr(0, sep);
  if (sep == std::string::npos) return out;
  const std::string rest = spec.substr(sep + 1);
  std::size_t at = 0;
  while (at <= rest.size()) {
    std::size_t end = rest.find(delimiter, at);
    if (end == std::string::npos) end = rest.size();
    const std::string item = rest.substr(at, end - at);
    if (!item.empty()) {
      const std::size_t eq = item.find('=');
      std::string key = item.substr(0, eq);
      std::string value = eq == std::string::npos ? "" : item.substr(eq + 1);
      if (key.empty()) return Status::InvalidArgument("option '" + item + "' has no name");
      if (out.options.size() >= 64) return Status::InvalidArgument("more than 64 options");
      out.options.emplace_back(std::move(key), std::move(value));
    }
    at = end + 1;
  }
  return out;
}

Result<long> ParseIntOption(const std::string& key, const std::string& value) {
  long v = 0;
  const char* first = value.data();
  const char* last = value.data() + value.size();
  auto [ptr, ec] = std::from_chars(first, last, v);
  if (value.empty() || ec != std::errc() || ptr != last) {
    return Status::InvalidArgument(key + "=" + value + " is not a whole number");
  }
  return v;
}

Result<double> ParseDoubleOption(const std::string& key, const std::string& value) {
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(v)) {
    return Status::InvalidArgument(key + "=" + value + " is not a finite number");
  }
  return v;
}

}  // namespace emotion::agent
