// The one command-line parser of the five programs (docs/development.md, "Flags"): each program
// declares its flags once, with their help and the range of their numbers, into the fields of
// its own options struct; Parse fills them and Usage prints them. The syntax (--name VALUE and
// --name=VALUE, unknown flags, a flag given twice, a missing value, --help and -h) is
// Boost.Program_options'; the numbers are checked here, so every program words a bad value the
// same way ("--db-max-mb needs a whole number from 1 to 16777216, not '0'").
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "emotion/status.h"

namespace emotion::ops {

class Flags {
 public:
  // `program` names the program in messages; `synopsis` is the usage's first lines
  // ("usage: emotion-server [options]").
  Flags(std::string program, std::string synopsis);
  ~Flags();
  Flags(const Flags&) = delete;
  Flags& operator=(const Flags&) = delete;

  // Names are long ("--name"), or a dash and one letter ("-o").
  //
  // --name VALUE into *out. `value` names the value in the usage ("HOST:PORT").
  Flags& Text(const std::string& name, std::string* out, const std::string& value,
              const std::string& help);
  // --name alone sets *out to `when_given`.
  Flags& Switch(const std::string& name, bool* out, const std::string& help,
                bool when_given = true);
  // --name alone runs `on` (after every value is checked).
  Flags& Action(const std::string& name, std::function<void()> on, const std::string& help);
  // --name N, a whole number from `min` to `max`, handed to `apply` (which may scale it into
  // the options: mebibytes into bytes, milliseconds into a duration).
  Flags& Integer(const std::string& name, std::int64_t min, std::int64_t max,
                 const std::function<void(std::int64_t)>& apply, const std::string& value,
                 const std::string& help);
  // --name N into *out, from `min` to `max`, of any integer type.
  template <typename Int>
  Flags& Integer(const std::string& name, Int* out, std::int64_t min, std::int64_t max,
                 const std::string& value, const std::string& help) {
    return Integer(
        name, min, max, [out](std::int64_t v) { *out = static_cast<Int>(v); }, value, help);
  }
  // --name X, a finite number from `min` to `max`.
  Flags& Number(const std::string& name, double* out, double min, double max,
                const std::string& value, const std::string& help);
  // --name VALUE handed to `take`, which writes it or says what is wrong with it. A repeatable
  // flag may be given any number of times, each value taken in order.
  Flags& Value(const std::string& name, std::function<Status(const std::string&)> take,
               const std::string& value, const std::string& help, bool repeatable = false);
  // Words among the flags that are not flags, in order (a command's arguments; the synopsis names
  // them). Without this, any is an error.
  Flags& Rest(std::vector<std::string>* out);
  // A paragraph of the usage after the flags.
  Flags& Note(const std::string& text);

  // Parses argv[1..]: what is given is written, the rest is left as it was. Every text, switch
  // and number is checked before any is written, so a command line that fails there changes
  // nothing; Value's flags are taken last. --help or -h sets help() and nothing else is checked.
  // INVALID_ARGUMENT names the flag and what was wrong.
  Status Parse(int argc, const char* const* argv);
  // The same for words that follow the program's name (a command's, after its verb).
  Status Parse(const std::vector<std::string>& words);
  bool help() const;
  // Whether --name was on the command line (after Parse).
  bool given(const std::string& name) const;
  // The synopsis and every flag with its value and help, as --help prints it.
  std::string Usage() const;
  // For main(): prints `status` and the usage to standard error and returns 2, the exit code of
  // a command line that does not parse; or prints the usage to standard output and returns 0 for
  // --help. Returns -1 when the program should go on.
  int Finish(const Status& status) const;
  // For main(), when the options parsed but do not hold together (a program's SanitizeOptions):
  // prints `status` to standard error, without the usage, and returns 2.
  int Refuse(const Status& status) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace emotion::ops
