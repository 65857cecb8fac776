#include "args.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ostream>

#include "commands.h"

namespace emotion::ctl {

int Fail(std::ostream& err, const std::string& what) {
  err << "emotionctl: " << what << "\n";
  return kExitFailure;
}

int UsageError(std::ostream& err, const std::string& what, const char* usage) {
  err << "emotionctl: " << what << "\n" << usage;
  return kExitUsage;
}

Args::Args(std::vector<std::string> argv, std::set<std::string> switches) {
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a.size() > 2 && a.rfind("--", 0) == 0) {
      const auto eq = a.find('=');
      std::string name = a.substr(0, eq);
      if (eq != std::string::npos) {
        options_[name] = a.substr(eq + 1);
      } else if (switches.count(name)) {
        options_[name] = "";
      } else if (i + 1 < argv.size()) {
        options_[name] = argv[++i];
      } else if (error_.empty()) {
        error_ = "option " + name + " needs a value";
      }
    } else if (a == "-o" && i + 1 < argv.size()) {
      options_["-o"] = argv[++i];
    } else if (a == "-o") {
      if (error_.empty()) error_ = "option -o needs a file name";
    } else {
      positionals_.push_back(a);
    }
  }
}

std::optional<std::string> Args::Next() {
  if (next_ >= positionals_.size()) return std::nullopt;
  return positionals_[next_++];
}

std::optional<std::string> Args::Option(const std::string& name) const {
  auto it = options_.find(name);
  if (it == options_.end()) return std::nullopt;
  return it->second;
}

bool Args::Has(const std::string& name) const { return options_.count(name) > 0; }

std::optional<std::string> Args::Unknown(const std::set<std::string>& allowed) const {
  for (const auto& [name, value] : options_) {
    if (!allowed.count(name)) return name;
  }
  return std::nullopt;
}

std::vector<std::string> Args::Rest() const {
  return {positionals_.begin() + static_cast<long>(next_), positionals_.end()};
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
    std::snprintf(buf, sizeof buf, "%s must be a number from %g to %g, not '%s'", name.c_str(), lo,
                  hi, text->c_str());
    if (error.empty()) error = buf;
    return std::nullopt;
  }
  return v;
}

}  // namespace emotion::ctl
