// emotionctl's command line: the words after the program, from which main() takes the command
// group and a group its verb, and whose flags the command then parses against its own
// declarations through the programs' one parser (ops/flags.h): an unknown flag, a missing value,
// a flag given twice or one that is not the command's is refused with the flag named.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "emotion/status.h"

namespace emotion::ctl {

// One flag a command takes: its name ("--format", or "-o" for the output file) and the value it
// takes ("csv|bvh"; nullptr for a switch). What each is for is in the command's usage text.
struct FlagSpec {
  const char* name;
  const char* value;
};

class Args {
 public:
  explicit Args(std::vector<std::string> words);

  // The next word that is not a flag, taken from the words: the group, then its verb. The
  // connection flags (--server, --ca, --token-file) may come before it, with their values; they
  // stay for the command to parse. Nothing when the next other word is a flag or there is none.
  // After Parse, the next positional word (Positional).
  std::optional<std::string> Next();
  // Whether --help or -h is among the words (before Parse too).
  bool WantsHelp() const;

  // Parses the words not taken against `flags`, the connection flags and --help (the
  // connection flags are the remote commands'; the others accept and ignore them, so a script
  // may give them to every call). Afterwards Option, Has and the positional words are read.
  // INVALID_ARGUMENT names what was wrong; `command` ("take import") goes in front of it.
  Status Parse(const std::string& command, const std::vector<FlagSpec>& flags);

  std::optional<std::string> Option(const std::string& name) const;  // "--format" -> its value
  bool Has(const std::string& name) const;                           // a flag given (after Parse)
  // The next positional word after Parse, taken; the ones left.
  std::optional<std::string> Positional();
  std::vector<std::string> Rest() const;

 private:
  std::vector<std::string> words_;
  std::map<std::string, std::string> values_;
  std::set<std::string> given_;
  std::vector<std::string> positionals_;
  std::size_t next_positional_ = 0;
  bool parsed_ = false;
};

// A whole argument as a finite number (strtod's form); nullopt otherwise.
std::optional<double> ParseNumber(const std::string& text);

// A number option within [lo, hi], `fallback` when it is not given; on a bad value nullopt, and
// `error` (when still empty) says what was wrong, in the words ops/flags.h uses.
std::optional<double> NumberOption(const Args& args, const std::string& name, double fallback,
                                   double lo, double hi, std::string& error);

}  // namespace emotion::ctl
