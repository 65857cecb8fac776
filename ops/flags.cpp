#include "ops/flags.h"

#include <algorithm>
#include <boost/program_options.hpp>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <set>
#include <sstream>

namespace emotion::ops {

namespace po = boost::program_options;

namespace {

// A flag as Boost.Program_options declares it: "--db" is "db", the short "-o" is ",o".
std::string Declared(const std::string& name) {
  if (name.rfind("--", 0) == 0) return name.substr(2);
  return name.size() == 2 && name[0] == '-' ? "," + name.substr(1) : name;
}
// ...and as it files its value: "db", and "-o" for a short flag.
std::string Bare(const std::string& name) {
  return name.rfind("--", 0) == 0 ? name.substr(2) : name;
}

std::string Shown(std::string value) {
  if (value.size() > 40) value = value.substr(0, 40) + "...";
  return "'" + value + "'";
}

constexpr const char* kRestName = "emotion-rest";

}  // namespace

struct Flags::Impl {
  struct Flag {
    std::string name;  // "--db"
    bool is_switch = false;
    // Valued flags: checks the value and, when `apply`, writes it.
    std::function<Status(const std::string&, bool apply)> set;
    std::function<void()> on;  // switches
    bool taken = false;        // Value's: checked and written last
    bool repeatable = false;   // Value's: any number of times
  };

  std::string program, synopsis;
  po::options_description described{100, 40};
  std::vector<Flag> flags;
  std::vector<std::string>* rest = nullptr;
  std::vector<std::string> notes;
  std::set<std::string> given;
  bool help = false;
  // The widest "--name VALUE" declared: the usage's first column is two wider, so that no help
  // text starts right after its flag (Boost.Program_options' own width can come out so).
  std::size_t widest = 13;  // "-h [ --help ]"

  void Widen(const std::string& name, const std::string& value) {
    widest = std::max(widest, name.size() + (value.empty() ? 0 : value.size() + 1));
  }

  void Valued(const std::string& name, const std::string& value, const std::string& help_text,
              std::function<Status(const std::string&, bool)> set) {
    described.add_options()(Declared(name).c_str(), po::value<std::string>()->value_name(value),
                            help_text.c_str());
    Widen(name, value);
    flags.push_back({name, false, std::move(set), {}});
  }
};

Flags::Flags(std::string program, std::string synopsis) : impl_(std::make_unique<Impl>()) {
  impl_->program = std::move(program);
  impl_->synopsis = std::move(synopsis);
  impl_->described.add_options()("help,h", "print this and exit");
}

Flags::~Flags() = default;

Flags& Flags::Text(const std::string& name, std::string* out, const std::string& value,
                   const std::string& help) {
  impl_->Valued(name, value, help, [out](const std::string& v, bool apply) {
    if (apply) *out = v;
    return Status::Ok();
  });
  return *this;
}

Flags& Flags::Switch(const std::string& name, bool* out, const std::string& help, bool when_given) {
  return Action(
      name, [out, when_given] { *out = when_given; }, help);
}

Flags& Flags::Action(const std::string& name, std::function<void()> on, const std::string& help) {
  impl_->described.add_options()(Declared(name).c_str(), help.c_str());
  impl_->Widen(name, "");
  impl_->flags.push_back({name, true, {}, std::move(on)});
  return *this;
}

Flags& Flags::Integer(const std::string& name, std::int64_t min, std::int64_t max,
                      const std::function<void(std::int64_t)>& apply, const std::string& value,
                      const std::string& help) {
  impl_->Valued(name, value, help, [name, min, max, apply](const std::string& text, bool write) {
    std::int64_t v = 0;
    const char* first = text.data();
    const char* last = text.data() + text.size();
    if (first != last && *first == '+') ++first;
    const auto [end, ec] = std::from_chars(first, last, v);
    if (text.empty() || ec != std::errc() || end != last || v < min || v > max) {
      return Status::InvalidArgument(name + " needs a whole number from " + std::to_string(min) +
                                     " to " + std::to_string(max) + ", not " + Shown(text));
    }
    if (write) apply(v);
    return Status::Ok();
  });
  return *this;
}

Flags& Flags::Number(const std::string& name, double* out, double min, double max,
                     const std::string& value, const std::string& help) {
  impl_->Valued(name, value, help, [name, out, min, max](const std::string& text, bool apply) {
    char* end = nullptr;
    const double v = text.empty() ? NAN : std::strtod(text.c_str(), &end);
    if (!std::isfinite(v) || end != text.c_str() + text.size() || v < min || v > max) {
      std::ostringstream range;
      range << min << " to " << max;
      return Status::InvalidArgument(name + " needs a number from " + range.str() + ", not " +
                                     Shown(text));
    }
    if (apply) *out = v;
    return Status::Ok();
  });
  return *this;
}

Flags& Flags::Value(const std::string& name, std::function<Status(const std::string&)> take,
                    const std::string& value, const std::string& help, bool repeatable) {
  // Given twice, a flag of one value is refused by the parser; a repeatable one collects.
  po::value_semantic* semantic =
      repeatable ? static_cast<po::value_semantic*>(
                       po::value<std::vector<std::string>>()->composing()->value_name(value))
                 : po::value<std::string>()->value_name(value);
  impl_->described.add_options()(Declared(name).c_str(), semantic, help.c_str());
  impl_->Widen(name, value);
  impl_->flags.push_back({name,
                          false,
                          [take = std::move(take)](const std::string& v, bool apply) {
                            return apply ? take(v) : Status::Ok();
                          },
                          {},
                          true,
                          repeatable});
  return *this;
}

Flags& Flags::Rest(std::vector<std::string>* out) {
  impl_->rest = out;
  return *this;
}

Flags& Flags::Note(const std::string& text) {
  impl_->notes.push_back(text);
  return *this;
}

Status Flags::Parse(int argc, const char* const* argv) {
  // A negative number or a lone "-" (standard output) after a flag that takes a value is that
  // value ("--drift -5", "-o -"), not a flag: joined as --drift=-5, -o- before
  // Boost.Program_options reads it.
  std::vector<std::string> words;
  for (int i = 0; i < argc; ++i) {
    const std::string w = argv[i];
    const bool valued =
        std::any_of(impl_->flags.begin(), impl_->flags.end(),
                    [&](const Impl::Flag& f) { return !f.is_switch && f.name == w; });
    const char* next = i + 1 < argc ? argv[i + 1] : nullptr;
    if (valued && next && next[0] == '-' &&
        (std::isdigit(static_cast<unsigned char>(next[1])) || next[1] == '.' || next[1] == 0)) {
      words.push_back(w + (w.rfind("--", 0) == 0 ? "=" : "") + next);
      ++i;
    } else {
      words.push_back(w);
    }
  }
  std::vector<const char*> joined;
  joined.reserve(words.size());
  for (const std::string& w : words) joined.push_back(w.c_str());
  argc = static_cast<int>(joined.size());
  argv = joined.data();

  po::options_description all;
  all.add(impl_->described);
  // Words that are not flags are collected either way, so a stray one is named below.
  po::positional_options_description positional;
  all.add_options()(kRestName, po::value<std::vector<std::string>>());
  positional.add(kRestName, -1);
  po::variables_map vm;
  try {
    po::store(
        po::command_line_parser(argc, argv)
            .options(all)
            .positional(positional)
            .style(po::command_line_style::unix_style & ~po::command_line_style::allow_guessing)
            .run(),
        vm);
  } catch (const po::error& e) {
    return Status::InvalidArgument(e.what());
  }
  if (vm.count("help")) {
    impl_->help = true;
    return Status::Ok();
  }
  if (!impl_->rest && vm.count(kRestName)) {
    return Status::InvalidArgument(Shown(vm[kRestName].as<std::vector<std::string>>().front()) +
                                   " is not a flag; flags begin with --");
  }
  // Every value checked before any is written: a command line that fails changes nothing.
  for (const Impl::Flag& flag : impl_->flags) {
    if (flag.is_switch || flag.taken || !vm.count(Bare(flag.name))) continue;
    if (Status s = flag.set(vm[Bare(flag.name)].as<std::string>(), false); !s.ok()) return s;
  }
  for (const Impl::Flag& flag : impl_->flags) {
    if (!vm.count(Bare(flag.name))) continue;
    impl_->given.insert(flag.name);
    if (flag.is_switch) {
      flag.on();
    } else if (!flag.taken) {
      (void)flag.set(vm[Bare(flag.name)].as<std::string>(), true);
    }
  }
  for (const Impl::Flag& flag : impl_->flags) {
    if (!flag.taken || !vm.count(Bare(flag.name))) continue;
    const po::variable_value& given = vm[Bare(flag.name)];
    const std::vector<std::string> values = flag.repeatable
                                                ? given.as<std::vector<std::string>>()
                                                : std::vector<std::string>{given.as<std::string>()};
    for (const std::string& v : values) {
      if (Status s = flag.set(v, true); !s.ok()) return s;
    }
  }
  if (impl_->rest && vm.count(kRestName))
    *impl_->rest = vm[kRestName].as<std::vector<std::string>>();
  return Status::Ok();
}

Status Flags::Parse(const std::vector<std::string>& words) {
  std::vector<const char*> argv{impl_->program.c_str()};
  for (const std::string& w : words) argv.push_back(w.c_str());
  return Parse(static_cast<int>(argv.size()), argv.data());
}

bool Flags::help() const { return impl_->help; }

bool Flags::given(const std::string& name) const { return impl_->given.count(name) > 0; }

std::string Flags::Usage() const {
  std::ostringstream out;
  out << impl_->synopsis << "\n\n";
  // Two spaces before each flag, and at least two after the widest, capped so the help keeps
  // 40 of the 100 columns.
  impl_->described.print(out, static_cast<unsigned>(std::min<std::size_t>(impl_->widest + 4, 60)));
  for (const std::string& note : impl_->notes) out << "\n" << note << "\n";
  // Boost.Program_options leaves a space at the end of each line it wraps.
  std::string usage;
  std::istringstream lines(out.str());
  for (std::string line; std::getline(lines, line);) {
    line.erase(line.find_last_not_of(' ') + 1);
    usage += line + "\n";
  }
  return usage;
}

int Flags::Finish(const Status& status) const {
  if (!status.ok()) {
    std::cerr << impl_->program << ": " << status.message() << "\n\n" << Usage();
    return 2;
  }
  if (impl_->help) {
    std::cout << Usage();
    return 0;
  }
  return -1;
}

int Flags::Refuse(const Status& status) const {
  std::cerr << impl_->program << ": " << status.message() << "\n";
  return 2;
}

}  // namespace emotion::ops
