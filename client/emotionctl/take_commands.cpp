// `emotionctl take info|export|import`: take files on this computer.
#include <cstdio>
#include <ostream>

#include "commands.h"
#include "emotion/take_bvh.h"
#include "emotion/take_csv.h"
#include "emotion/take_file.h"
#include "files.h"

namespace emotion::ctl {
namespace {

constexpr const char* kUsage = R"(usage:
  emotionctl take info FILE.take
  emotionctl take export --format csv|bvh IN.take OUT      (OUT may be - for standard output)
  emotionctl take import --format csv IN.csv OUT.take [--routine ID] [--player NAME]
)";

int Info(const std::string& path, std::ostream& out, std::ostream& err) {
  TakeReadReport report;
  auto take = ReadTakeFile(path, &report);
  if (!take.ok()) return Fail(err, take.status().message());
  const TakeInfo& i = take->info;
  char line[200];
  out << "file:        " << path << "\n";
  out << "routine:     " << (i.routine.empty() ? "-" : i.routine) << "\n";
  out << "player:      " << (i.player.empty() ? "-" : i.player) << "\n";
  out << "recorded at: " << (i.recorded_at.empty() ? "-" : i.recorded_at) << "\n";
  out << "source:      " << (i.source.empty() ? "-" : i.source) << "\n";
  std::snprintf(line, sizeof line, "frames:      %zu at %.6g Hz, %.2f s\n", take->frames.size(),
                i.rate_hz, take->DurationS());
  out << line;
  if (report.truncated()) {
    out << "damaged:     the last " << report.truncated_bytes
        << " bytes were an incomplete block and were ignored\n";
  }
  auto at = MilestoneFrames(*take);
  if (!at.ok()) {
    out << "milestones:  out of order: " << at.status().message() << "\n";
    return kExitOk;
  }
  out << "milestones:  " << at->size() << "\n";
  for (std::size_t k = 0; k < at->size(); ++k) {
    std::snprintf(line, sizeof line, "  %2zu at %8.2f s (frame %zu)\n", k + 1,
                  take->frames[(*at)[k]].time_s, (*at)[k]);
    out << line;
  }
  return kExitOk;
}

int Export(const std::string& format, const std::string& in, const std::string& out_path,
           std::ostream& err) {
  auto take = ReadTakeFile(in);
  if (!take.ok()) return Fail(err, take.status().message());
  std::string content;
  if (format == "csv") {
    content = TakeToCsv(*take);
  } else if (format == "bvh") {
    content = TakeToBvh(*take);
  } else {
    return UsageError(err, "take export: --format must be csv or bvh, not '" + format + "'", kUsage);
  }
  if (auto s = WriteWholeFile(out_path, content); !s.ok()) return Fail(err, s.message());
  return kExitOk;
}

int Import(const std::string& format, const std::string& in, const std::string& out_path,
           const Args& args, std::ostream& err) {
  if (format != "csv") {
    return UsageError(err, "take import: --format must be csv, not '" + format + "'", kUsage);
  }
  auto text = ReadWholeFile(in);
  if (!text.ok()) return Fail(err, text.status().message());
  TakeInfo info;
  info.routine = args.Option("--routine").value_or("");
  info.player = args.Option("--player").value_or("");
  info.recorded_at = UtcNowIso8601();
  info.source = "csv:" + in;
  if (info.source.size() > kMaxInfoStringBytes) info.source.resize(kMaxInfoStringBytes);
  if (auto s = ValidateInfo(info); !s.ok()) return Fail(err, s.message());
  auto take = TakeFromCsv(*text, info);
  if (!take.ok()) return Fail(err, take.status().WithContext(in).message());
  if (auto s = WriteTakeFile(out_path, *take); !s.ok()) return Fail(err, s.message());
  return kExitOk;
}

}  // namespace

int RunTakeCommand(Args& args, std::ostream& out, std::ostream& err) {
  const auto verb = args.Next();
  if (!verb || args.Has("--help")) return UsageError(err, "take: what to do?", kUsage);
  if (auto unknown = args.Unknown({"--format", "--routine", "--player"})) {
    return UsageError(err, "take: unknown option " + *unknown, kUsage);
  }
  if (*verb == "info") {
    const auto file = args.Next();
    if (!file || !args.Rest().empty()) return UsageError(err, "take info: one FILE please", kUsage);
    return Info(*file, out, err);
  }
  if (*verb == "export" || *verb == "import") {
    const auto format = args.Option("--format");
    const auto in = args.Next();
    const auto out_path = args.Next();
    if (!format) return UsageError(err, "take " + *verb + ": --format is required", kUsage);
    if (!in || !out_path || !args.Rest().empty()) {
      return UsageError(err, "take " + *verb + ": wants IN and OUT", kUsage);
    }
    return *verb == "export" ? Export(*format, *in, *out_path, err)
                             : Import(*format, *in, *out_path, args, err);
  }
  return UsageError(err, "take: unknown command '" + *verb + "'", kUsage);
}

}  // namespace emotion::ctl
