// `emotionctl routine list|show|check|export`: the routines built into the programs.
#include <cstdio>
#include <ostream>

#include "commands.h"
#include "emotion/routine.h"
#include "emotion/take_bvh.h"
#include "emotion/take_csv.h"
#include "emotion/take_file.h"
#include "files.h"

namespace emotion::ctl {
namespace {

constexpr const char* kUsage = R"(usage:
  emotionctl routine list
  emotionctl routine show ID|FILE.routine
  emotionctl routine check FILE.routine         parse a routine file and report the first error
  emotionctl routine export ID|FILE.routine -o OUT [--format take|csv|bvh]
)";

// A built-in id, or a path to a routine file.
Result<Routine> LoadRoutine(const std::string& name) {
  if (name.size() > 8 && name.ends_with(".routine")) {
    auto text = ReadWholeFile(name);
    if (!text.ok()) return text.status();
    return ParseRoutine(*text, name);
  }
  return BuiltinRoutine(name);
}

// The expert take of what LoadRoutine loaded: a built-in routine's own (a recording, for one
// recorded from a person), or the one a routine file's poses make.
Take ExpertOf(const std::string& name, const Routine& routine) {
  if (!(name.size() > 8 && name.ends_with(".routine"))) {
    if (auto builtin = BuiltinExpertTake(name); builtin.ok()) return std::move(*builtin);
  }
  return MakeExpertTake(routine);
}

std::string Fixed(double v, int decimals) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

int List(std::ostream& out, std::ostream& err) {
  for (const auto& id : BuiltinRoutineIds()) {
    auto r = BuiltinRoutine(id);
    if (!r.ok()) return Fail(err, r.status().message());
    const Take expert = ExpertOf(id, *r);
    out << id << "\t" << r->milestones.size() << " milestones\t" << Fixed(expert.DurationS(), 1)
        << " s\t" << r->title << "\n";
  }
  return kExitOk;
}

int Show(const Routine& r, const Take& expert, std::ostream& out) {
  auto at = MilestoneFrames(expert);
  out << r.title << " (" << r.id << "), " << r.milestones.size() << " milestones, expert "
      << Fixed(expert.DurationS(), 1) << " s at " << Fixed(r.rate_hz, 0) << " Hz\n\n";
  out << "  #  at (s)  tolerance  hold  pose\n";
  for (const Milestone& m : r.milestones) {
    char line[160];
    std::snprintf(line, sizeof line, "%3u  %6.1f  %6.1f deg  %4.1fs  ", m.number,
                  at.ok() ? expert.frames[(*at)[m.number - 1]].time_s : 0.0, m.gate.tolerance_deg,
                  m.gate.hold_s);
    out << line << m.title << "\n";
  }
  return kExitOk;
}

int Export(Take expert, const std::string& format, const std::string& path, std::ostream& err) {
  expert.info.recorded_at = UtcNowIso8601();
  Status s;
  if (format == "take") {
    s = path == "-" ? WriteWholeFile(path, EncodeTake(expert)) : WriteTakeFile(path, expert);
  } else if (format == "csv") {
    s = WriteWholeFile(path, TakeToCsv(expert));
  } else if (format == "bvh") {
    s = WriteWholeFile(path, TakeToBvh(expert));
  } else {
    return UsageError(err, "unknown format '" + format + "' (take, csv or bvh)", kUsage);
  }
  if (!s.ok()) return Fail(err, s.message());
  return kExitOk;
}

}  // namespace

int RunRoutineCommand(Args& args, std::ostream& out, std::ostream& err) {
  const auto verb = args.Next();
  if (!verb || args.Has("--help")) return UsageError(err, "routine: what to do?", kUsage);
  if (auto unknown = args.Unknown({"-o", "--format"})) {
    return UsageError(err, "routine: unknown option " + *unknown, kUsage);
  }
  if (*verb == "list") return List(out, err);
  if (*verb != "show" && *verb != "check" && *verb != "export") {
    return UsageError(err, "routine: unknown command '" + *verb + "'", kUsage);
  }
  const auto name = args.Next();
  if (!name) return UsageError(err, "routine " + *verb + ": which routine?", kUsage);
  if (!args.Rest().empty()) return UsageError(err, "routine: too many arguments", kUsage);
  auto routine = LoadRoutine(*name);
  if (!routine.ok()) return Fail(err, routine.status().message());
  if (*verb == "show") return Show(*routine, ExpertOf(*name, *routine), out);
  if (*verb == "check") {
    out << *name << ": ok, " << routine->milestones.size() << " milestones\n";
    return kExitOk;
  }
  const auto path = args.Option("-o");
  if (!path) return UsageError(err, "routine export: -o FILE is required", kUsage);
  return Export(ExpertOf(*name, *routine), args.Option("--format").value_or("take"), *path, err);
}

}  // namespace emotion::ctl
