// `emotionctl take info|export|import|cut`: take files on this computer.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>

#include "commands.h"
#include "emotion/bvh_import.h"
#include "emotion/calibration.h"
#include "emotion/take_bvh.h"
#include "emotion/take_csv.h"
#include "emotion/take_file.h"
#include "emotion/take_opensense.h"
#include "files.h"

namespace emotion::ctl {
namespace {

constexpr const char* kUsage = R"(usage:
  emotionctl take info FILE.take
  emotionctl take export --format csv|bvh|opensense IN.take OUT      (OUT may be - for standard output)
      opensense: OpenSim's IMU orientations (.sto) of the worn segments, for OpenSense.
  emotionctl take import --format csv IN.csv OUT.take [--routine ID] [--player NAME]
  emotionctl take import --format opensense IN.sto OUT.take [--routine ID] [--player NAME]
      an OpenSense orientations file: columns by IMU name (pelvis_imu, femur_l_imu, ...).
  emotionctl take import --format bvh IN.bvh OUT.take [--skeleton NAME|MAP_FILE] [--rate HZ]
                         [--routine ID] [--player NAME]
      --skeleton: a built-in map of joints to segments (cmu, mvn, mixamo, rokoko, emotion) or
      a file of lines 'segment JointName'; without it the joint names choose a built-in one.
      --rate: frames per second of the take, 1 to 1000 (default 100).
  emotionctl take import --format mtmanager DIR|FILES... OUT.take --map MAP [--standing FROM:TO|none]
      Xsens MT Manager's text exports, one a sensor (a folder: its .txt files). MAP: lines
      'DEVICE_ID segment', or OpenSim's myIMUMappings.xml. --standing (default 0:1): the person
      stands upright, arms hanging. Segments without a sensor are not worn.
  emotionctl take import --format mtb IN.mtb OUT.take --map MAP [--standing FROM:TO|none]
      MT Manager's .mtb log (MTx on an Xbus Master, one MTx, an MTi's MTData2), the same map.
  ... import ... [--standing FROM:TO]
      --standing: a full reset of the trunk and the legs from the seconds FROM to TO, in which the
      person stands upright (arms anyhow), as our sensors' calibration would make them read.
  emotionctl take cut IN.take OUT.take --from S --to S [--milestones T,T,...]
      the frames from S to S seconds, timed from the first of them; with --milestones, milestone
      k's marker on the frame nearest the k-th time (seconds in IN), the other markers cleared.
)";

// "A:B" and "A,B,C" of numbers: nothing when a part is not a number.
std::optional<std::vector<double>> Numbers(const std::string& text, char separator) {
  std::vector<double> out;
  std::size_t from = 0;
  while (from <= text.size()) {
    const std::size_t to = std::min(text.find(separator, from), text.size());
    const auto v = ParseNumber(text.substr(from, to - from));
    if (!v || out.size() >= kMaxMilestones) return std::nullopt;
    out.push_back(*v);
    from = to + 1;
  }
  return out;
}

int Cut(const std::string& in, const std::string& out_path, const Args& args, std::ostream& err) {
  const auto seconds = [&](const char* name) -> std::optional<double> {
    const auto v = args.Option(name);
    return v ? ParseNumber(*v) : std::nullopt;
  };
  const auto from = seconds("--from");
  const auto to = seconds("--to");
  if (!from || !to) return UsageError(err, "take cut: --from and --to want seconds", kUsage);
  std::vector<double> marks;
  if (const auto m = args.Option("--milestones")) {
    auto parsed = Numbers(*m, ',');
    if (!parsed)
      return UsageError(err, "take cut: --milestones wants seconds separated by commas", kUsage);
    marks = std::move(*parsed);
  }
  auto take = ReadTakeFile(in);
  if (!take.ok()) return Fail(err, take.status().message());
  auto cut = TakeExcerpt(*take, *from, *to, marks);
  if (!cut.ok()) return Fail(err, cut.status().WithContext(in).message());
  if (auto s = WriteTakeFile(out_path, *cut); !s.ok()) return Fail(err, s.message());
  return kExitOk;
}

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
  out << "worn:        "
      << (i.worn.IsAll() ? "all " + std::to_string(kSegmentCount) + " segments"
                         : SegmentSetNames(i.worn) + " (" + std::to_string(i.worn.Count()) +
                               " of " + std::to_string(kSegmentCount) + ")")
      << "\n";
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
    std::snprintf(line, sizeof line, "  %2zu at %8.2f s (frame %zu)", k + 1,
                  take->frames[(*at)[k]].time_s, (*at)[k]);
    out << line;
    // A live take's gate records: what the gate did there (take file version 3).
    const auto record = std::find_if(i.gate.begin(), i.gate.end(),
                                     [&](const GateRecord& r) { return r.milestone == k + 1; });
    if (record != i.gate.end()) {
      std::snprintf(line, sizeof line, ": the expert waited %.1f s, hold %.1f s at %.0f degrees%s",
                    record->waited_s, record->required_hold_s, record->tolerance_deg,
                    record->skipped ? ", skipped" : "");
      out << line;
    }
    out << "\n";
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
  } else if (format == "opensense") {
    content = TakeToOpenSense(*take);
  } else {
    return UsageError(
        err, "take export: --format must be csv, bvh or opensense, not '" + format + "'", kUsage);
  }
  if (auto s = WriteWholeFile(out_path, content); !s.ok()) return Fail(err, s.message());
  return kExitOk;
}

// The --skeleton option: a built-in map's name, else a map file's path.
Result<BvhSkeletonMap> SkeletonOption(const std::string& value) {
  auto builtin = BuiltInBvhSkeleton(value);
  if (builtin.ok()) return builtin;
  auto text = ReadWholeFile(value, kMaxBvhSkeletonMapBytes);
  if (!text.ok()) {
    return Status::NotFound("--skeleton " + value + ": not a built-in skeleton (" +
                            builtin.status().message() + ") nor a map file (" +
                            text.status().message() + ")");
  }
  return ParseBvhSkeletonMap(*text, value);
}

void PrintBvhReport(const std::string& in, const Take& take, const BvhImportReport& r,
                    std::ostream& out) {
  char line[200];
  std::snprintf(line, sizeof line,
                "%s: skeleton %s%s, %zu BVH frames at %.6g Hz%s -> %zu frames at %.6g Hz\n",
                in.c_str(), r.skeleton.c_str(), r.detected ? " (by its joint names)" : "",
                r.bvh_frames, 1.0 / r.bvh_frame_time_s,
                r.dropped_rest_frame ? " (the first, a rest pose, dropped)" : "",
                take.frames.size(), take.info.rate_hz);
  out << line;
  for (const BvhHinge& h : r.hinges) {
    if (h.estimated) {
      std::snprintf(line, sizeof line,
                    "  %s hinge: bent up to %.0f degrees, axis turned %.1f degrees\n",
                    std::string(SegmentName(h.segment)).c_str(), h.largest_bend_deg,
                    std::round(h.turn_deg * 10) / 10 + 0.0);  // + 0.0: no "-0.0"
    } else {
      std::snprintf(line, sizeof line,
                    "  %s hinge: bent at most %.0f degrees, the file's rest frame kept\n",
                    std::string(SegmentName(h.segment)).c_str(), h.largest_bend_deg);
    }
    out << line;
  }
}

// A CSV error names the line and column; the file's name goes before them.
Result<Take> ImportCsv(const std::string& text, const std::string& in, const TakeInfo& info) {
  auto take = TakeFromCsv(text, info);
  if (!take.ok()) return take.status().WithContext(in);
  return take;
}

// A BVH error names the file and the line itself.
Result<Take> ImportBvh(const std::string& text, const std::string& in, const Args& args,
                       double rate_hz, TakeInfo info, std::ostream& out) {
  BvhImportOptions options;
  options.info = std::move(info);
  options.rate_hz = rate_hz;
  if (const auto skeleton = args.Option("--skeleton")) {
    auto map = SkeletonOption(*skeleton);
    if (!map.ok()) return map.status();
    options.skeleton = std::move(map).value();
  }
  BvhImportReport report;
  auto take = TakeFromBvh(text, in, options, &report);
  if (take.ok()) PrintBvhReport(in, *take, report, out);
  return take;
}

// An OpenSense error names the file and the line itself; the report says which columns were used.
Result<Take> ImportOpenSense(const std::string& text, const std::string& in, const TakeInfo& info,
                             std::ostream& out) {
  OpenSenseImportReport report;
  auto take = TakeFromOpenSense(text, in, info, &report);
  if (!take.ok()) return take;
  char line[200];
  std::snprintf(line, sizeof line, "%s: %zu IMUs -> %zu frames at %.6g Hz (%s)\n", in.c_str(),
                report.imus.size(), take->frames.size(), take->info.rate_hz,
                report.rate_from_header ? "DataRate" : "from the times");
  out << line;
  const auto names = [](const std::vector<std::string>& list) {
    std::string joined;
    for (const std::string& n : list) joined += (joined.empty() ? "" : ", ") + n;
    return joined;
  };
  out << "  used: " << names(report.imus) << "\n";
  if (!report.ignored.empty())
    out << "  ignored (no segment of ours): " << names(report.ignored) << "\n";
  SegmentSet unworn = SegmentSet::All();
  for (Segment s : kAllSegments) {
    if (take->info.worn.Has(s)) unworn.Remove(s);
  }
  if (!unworn.Empty()) out << "  unworn (no column): " << SegmentSetNames(unworn) << "\n";
  return take;
}

int Import(const std::string& format, const std::string& in, const std::string& out_path,
           const Args& args, std::ostream& out, std::ostream& err) {
  if (format != "csv" && format != "bvh" && format != "opensense") {
    return UsageError(
        err, "take import: --format must be csv, bvh or opensense, not '" + format + "'", kUsage);
  }
  if ((format == "csv" || format == "opensense") &&
      (args.Has("--skeleton") || args.Has("--rate"))) {
    return UsageError(err, "take import: --skeleton and --rate are for --format bvh", kUsage);
  }
  std::string error;
  const auto rate = NumberOption(args, "--rate", 100, 1, kMaxRateHz, error);
  if (!rate) return UsageError(err, "take import: " + error, kUsage);
  auto text = ReadWholeFile(in, kMaxImportFileBytes);
  if (!text.ok()) return Fail(err, text.status().message());
  TakeInfo info;
  info.routine = args.Option("--routine").value_or("");
  info.player = args.Option("--player").value_or("");
  info.recorded_at = UtcNowIso8601();
  info.source = format + ":" + in;  // the BVH import sets its own, the same way
  if (info.source.size() > kMaxInfoStringBytes) info.source.resize(kMaxInfoStringBytes);
  if (auto s = ValidateInfo(info); !s.ok()) return Fail(err, s.message());
  auto take = format == "bvh"         ? ImportBvh(*text, in, args, *rate, info, out)
              : format == "opensense" ? ImportOpenSense(*text, in, info, out)
                                      : ImportCsv(*text, in, info);
  if (!take.ok()) return Fail(err, take.status().message());
  if (const auto standing = args.Option("--standing")) {
    const auto span = Numbers(*standing, ':');
    if (!span || span->size() != 2)
      return UsageError(err, "take import: --standing wants FROM:TO seconds", kUsage);
    take = WithStandingReset(*take, (*span)[0], (*span)[1]);
    if (!take.ok()) return Fail(err, take.status().WithContext(in).message());
  }
  if (auto s = WriteTakeFile(out_path, *take); !s.ok()) return Fail(err, s.message());
  return kExitOk;
}

}  // namespace

int RunTakeCommand(Args& args, std::ostream& out, std::ostream& err) {
  const auto verb = args.Next();
  if (!verb || args.WantsHelp()) return UsageError(err, "take: what to do?", kUsage);
  if (Status s = args.Parse("take " + *verb, {{"--format", "FORMAT"},
                                              {"--routine", "ID"},
                                              {"--player", "NAME"},
                                              {"--skeleton", "NAME|MAP_FILE"},
                                              {"--rate", "HZ"},
                                              {"--standing", "FROM:TO"},
                                              {"--from", "S"},
                                              {"--to", "S"},
                                              {"--milestones", "T,T,..."},
                                              {"--map", "FILE"}});
      !s.ok()) {
    return UsageError(err, s.message(), kUsage);
  }
  if (*verb == "info") {
    const auto file = args.Next();
    if (!file || !args.Rest().empty()) return UsageError(err, "take info: one FILE please", kUsage);
    return Info(*file, out, err);
  }
  if (*verb == "cut") {
    const auto in = args.Next();
    const auto out_path = args.Next();
    if (!in || !out_path || !args.Rest().empty())
      return UsageError(err, "take cut: wants IN and OUT", kUsage);
    return Cut(*in, *out_path, args, err);
  }
  if (*verb == "import" && args.Option("--format") == "mtmanager")
    return ImportMtManager(args, out, err);
  if (*verb == "import" && args.Option("--format") == "mtb") return ImportMtb(args, out, err);
  if (*verb == "export" || *verb == "import") {
    const auto format = args.Option("--format");
    const auto in = args.Next();
    const auto out_path = args.Next();
    if (!format) return UsageError(err, "take " + *verb + ": --format is required", kUsage);
    if (!in || !out_path || !args.Rest().empty()) {
      return UsageError(err, "take " + *verb + ": wants IN and OUT", kUsage);
    }
    return *verb == "export" ? Export(*format, *in, *out_path, err)
                             : Import(*format, *in, *out_path, args, out, err);
  }
  return UsageError(err, "take: unknown command '" + *verb + "'", kUsage);
}

}  // namespace emotion::ctl
