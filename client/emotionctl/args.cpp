#include "args.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ostream>

#include "commands.h"
#include "ops/flags.h"

namespace emotion::ctl {

int Fail(std::ostream& err, const std::string& what) {
  err << "emotionctl: " << what << "\n";
  return kExitFailure;
}

int UsageError(std::ostream& err, const std::string& what, const char* usage) {
  err << "emotionctl: " << what << "\n" << usage;
  return kExitUsage;
}

namespace {

// The remote commands' connection (remote_commands.cpp), which any command accepts.
const FlagSpec kConnectionFlags[] = {
    {"--server", "HOST:PORT"}, {"--ca", "FILE"}, {"--token-file", "FILE"}};

bool TakesValue(const std::string& word) {
  for (const FlagSpec& f : kConnectionFlags) {
    if (word == f.name) return true;
  }
  return false;
}

}  // namespace

Args::Args(std::vector<std::string> words) : words_(std::move(words)) {}

std::optional<std::string> Args::Next() {
  if (parsed_) return Positional();
  for (std::size_t i = 0; i < words_.size(); ++i) {
    const std::string& w = words_[i];
    if (TakesValue(w)) {
      ++i;  // its value
      continue;
    }
    if (w.rfind("--", 0) == 0 && TakesValue(w.substr(0, w.find('=')))) continue;
    if (!w.empty() && w[0] == '-') return std::nullopt;
    std::string word = w;
    words_.erase(words_.begin() + static_cast<long>(i));
    return word;
  }
  return std::nullopt;
}

bool Args::WantsHelp() const {
  for (const std::string& w : words_) {
    if (w == "--help" || w == "-h") return true;
  }
  return false;
}

Status Args::Parse(const std::string& command, const std::vector<FlagSpec>& flags) {
  ops::Flags parser("emotionctl " + command, "");
  std::vector<std::string> names;
  auto declare = [&](const FlagSpec& f) {
    names.emplace_back(f.name);
    if (f.value) {
      parser.Text(f.name, &values_[f.name], f.value, "");
    } else {
      parser.Action(
          f.name, [] {}, "");
    }
  };
  for (const FlagSpec& f : flags) declare(f);
  for (const FlagSpec& f : kConnectionFlags) {
    if (std::find(names.begin(), names.end(), f.name) == names.end()) declare(f);
  }
  parser.Rest(&positionals_);
  Status parsed = parser.Parse(words_);
  if (!parsed.ok()) return Status::InvalidArgument(command + ": " + parsed.message());
  parsed_ = true;
  for (const std::string& name : names) {
    if (parser.given(name)) given_.insert(name);
  }
  if (parser.help()) given_.insert("--help");
  return Status::Ok();
}

std::optional<std::string> Args::Option(const std::string& name) const {
  const auto it = values_.find(name);
  if (!given_.count(name) || it == values_.end()) return std::nullopt;
  return it->second;
}

bool Args::Has(const std::string& name) const { return given_.count(name) > 0; }

std::optional<std::string> Args::Positional() {
  if (next_positional_ >= positionals_.size()) return std::nullopt;
  return positionals_[next_positional_++];
}

std::vector<std::string> Args::Rest() const {
  return {positionals_.begin() + static_cast<long>(next_positional_), positionals_.end()};
}

std::optional<double> ParseNumber(const std::string& text) {
  if (text.empty()) return std::nullopt;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (errno != 0 || end != text.c_str() + text.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

// A number option within [lo, hi]; on a bad value, `error` says what was wrong.
std::optional<double> NumberOption(const Args& args, const std::string& name, double fallback,
                                   double lo, double hi, std::string& error) {
  const auto text = args.Option(name);
  if (!text) return fallback;
  const auto v = ParseNumber(*text);
  if (!v || *v < lo || *v > hi) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s needs a number from %g to %g, not '%.40s'", name.c_str(), lo,
                  hi, text->c_str());
    if (error.empty()) error = buf;
    return std::nullopt;
  }
  return v;
}

}  // namespace emotion::ctl
