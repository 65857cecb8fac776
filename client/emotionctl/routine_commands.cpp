// `emotionctl routine list|show|check|export|author`: the routines built into the programs, and
// a routine made from a recording.
#include <cstdio>
#include <optional>
#include <ostream>

#include "commands.h"
#include "emotion/authoring.h"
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
  emotionctl routine author --take T.take [--like ID|FILE.routine] -o OUT.routine
                            [--still DEG_PER_S] [--min-hold S] [--id ID] [--title TEXT]
      a routine from a recording: its holds (every worn segment slower than --still, default
      25 deg/s, for --min-hold, default 0.3 s; a flowing sequence wants --still 40 --min-hold 0)
      become the milestones, matched in order to the routine --like names. Writes OUT.routine
      and beside it OUT.take, its expert take; the id is OUT's name unless --id gives one.
      `emotionctl routine upload OUT.routine --expert-take OUT.take` takes them as they are.
)";

// A built-in id, or a path to a routine file.
Result<Routine> LoadRoutine(const std::string& name) {
  if (name.size() > 8 && name.ends_with(".routine")) {
    auto text = ReadWholeFile(name, kMaxRoutineFileBytes);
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

// "x.routine" -> "x.take"; "x" -> "x.take".
std::string TakeBeside(const std::string& routine_path) {
  const std::string stem =
      routine_path.ends_with(".routine")
          ? routine_path.substr(0, routine_path.size() - std::string(".routine").size())
          : routine_path;
  return stem + ".take";
}

// The file name without its folder and ".routine": the id a routine written there gets.
std::string IdFromPath(const std::string& routine_path) {
  std::string name = routine_path.substr(routine_path.find_last_of('/') + 1);
  if (name.ends_with(".routine")) name.resize(name.size() - std::string(".routine").size());
  return name;
}

int Author(Args& args, std::ostream& out, std::ostream& err) {
  const auto take_path = args.Option("--take");
  const auto path = args.Option("-o");
  if (!take_path) return UsageError(err, "routine author: --take T.take is required", kUsage);
  if (!path || *path == "-")
    return UsageError(err, "routine author: -o FILE.routine is required", kUsage);
  if (!args.Rest().empty()) return UsageError(err, "routine author: too many arguments", kUsage);
  AuthoringOptions options;
  std::string error;
  const auto still =
      NumberOption(args, "--still", options.stillness.still_deg_per_s, 1, 1000, error);
  const auto min_hold =
      NumberOption(args, "--min-hold", options.stillness.min_hold_s, 0, 60, error);
  if (!still || !min_hold) return UsageError(err, "routine author: " + error, kUsage);
  options.stillness.still_deg_per_s = *still;
  options.stillness.min_hold_s = *min_hold;
  options.id = args.Option("--id").value_or(IdFromPath(*path));
  options.title = args.Option("--title").value_or("");
  auto take = ReadTakeFile(*take_path);
  if (!take.ok()) return Fail(err, take.status().message());
  std::optional<Routine> like;
  if (const auto name = args.Option("--like")) {
    auto loaded = LoadRoutine(*name);
    if (!loaded.ok()) return Fail(err, loaded.status().message());
    like = std::move(*loaded);
    options.like = &*like;
    if (options.title.empty()) options.title = like->title;
  }
  auto authored = AuthorRoutine(*take, options);
  if (!authored.ok()) return Fail(err, *take_path + ": " + authored.status().message());
  out << *take_path << ": " << Fixed(take->DurationS(), 2) << " s at "
      << Fixed(take->info.rate_hz, 0)
      << " Hz, worn: " << (take->info.worn.IsAll() ? "all" : SegmentSetNames(take->info.worn))
      << "\n"
      << AuthoringReport(*authored, options.stillness, options.like);
  authored->expert.info.recorded_at =
      take->info.recorded_at.empty() ? UtcNowIso8601() : take->info.recorded_at;
  const std::string expert_path = TakeBeside(*path);
  if (Status s = WriteWholeFile(*path, authored->text); !s.ok()) return Fail(err, s.message());
  if (Status s = WriteTakeFile(expert_path, authored->expert); !s.ok())
    return Fail(err, s.message());
  out << "wrote " << *path << " and its expert take " << expert_path << "\n";
  return kExitOk;
}

}  // namespace

int RunRoutineCommand(Args& args, std::ostream& out, std::ostream& err) {
  const auto verb = args.Next();
  if (!verb || args.WantsHelp()) return UsageError(err, "routine: what to do?", kUsage);
  if (*verb == "author") {
    if (Status s = args.Parse("routine author", {{"-o", "FILE.routine"},
                                                 {"--take", "T.take"},
                                                 {"--like", "ID"},
                                                 {"--still", "DEG_PER_S"},
                                                 {"--min-hold", "S"},
                                                 {"--id", "ID"},
                                                 {"--title", "TITLE"}});
        !s.ok()) {
      return UsageError(err, s.message(), kUsage);
    }
    return Author(args, out, err);
  }
  if (Status s = args.Parse("routine " + *verb, {{"-o", "FILE"}, {"--format", "take|csv|bvh"}});
      !s.ok()) {
    return UsageError(err, s.message(), kUsage);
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
