// A small command-line parser for emotionctl: positionals plus `--flag value` / `--flag=value`
// options and boolean switches, with usage errors as messages.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace emotion::ctl {

class Args {
 public:
  // `switches` are options that take no value (--json, --help).
  Args(std::vector<std::string> argv, std::set<std::string> switches);

  // The next positional argument, consumed; nullopt when there is none.
  std::optional<std::string> Next();
  std::optional<std::string> Option(const std::string& name) const;  // "--format" -> value
  bool Has(const std::string& name) const;                           // a switch or option given
  // Every option given must be one of `allowed`; the first that is not is returned, for the error.
  std::optional<std::string> Unknown(const std::set<std::string>& allowed) const;
  // Positionals left over after the command consumed what it needs.
  std::vector<std::string> Rest() const;
  const std::string& error() const { return error_; }  // non-empty when parsing failed

 private:
  std::vector<std::string> positionals_;
  std::size_t next_ = 0;
  std::map<std::string, std::string> options_;
  std::string error_;
};

// A whole argument as a finite number (strtod's form); nullopt otherwise.
std::optional<double> ParseNumber(const std::string& text);

// A number option within [lo, hi], `fallback` when it is not given; on a bad value nullopt, and
// `error` (when still empty) says what was wrong.
std::optional<double> NumberOption(const Args& args, const std::string& name, double fallback,
                                   double lo, double hi, std::string& error);

}  // namespace emotion::ctl
