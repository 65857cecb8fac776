// `emotionctl take import --format mtmanager` and `--format mtb`: Xsens MT Manager's text
// exports, one file a sensor, or its .mtb log of the Xbus messages, made into a take with a map of
// which device sat where (docs/take-format.md, "MT Manager in").
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <ostream>

#include "capture-agent/sources/xsens/mtb.h"
#include "commands.h"
#include "emotion/file_read.h"
#include "emotion/mtmanager_import.h"
#include "emotion/take_file.h"
#include "files.h"

namespace emotion::ctl {
namespace {

constexpr const char* kUsage = R"(usage:
  emotionctl take import --format mtmanager DIR|FILE.txt... OUT.take --map MAP
                         [--standing FROM:TO|none] [--routine ID] [--player NAME]
      MT Manager's text exports, one a sensor with its device id in the name (a folder: its
      .txt files). MAP: lines 'DEVICE_ID segment' (00B42279 pelvis), or OpenSim's
      myIMUMappings.xml. Segments no sensor maps to are not worn.
      --standing: the seconds in which the person stands upright, arms hanging, for the full
      reset that finds how each sensor sits on its segment (default 0:1); none keeps the
      sensors' own frames.
  emotionctl take import --format mtb IN.mtb OUT.take --map MAP [--standing FROM:TO|none]
                         [--routine ID] [--player NAME]
      MT Manager's .mtb log: the orientations of an Xbus Master's MTx, a single MTx, or an
      MTi's MTData2, with the same map and options. MTw (Awinda snapshots) are listed, not read.
)";

// The files a positional names: a folder's .txt files in name order, or the file itself.
Result<std::vector<std::string>> ExportFiles(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_directory(path, ec)) return std::vector<std::string>{path};
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(path, ec)) {
    if (entry.is_regular_file() && entry.path().extension() == ".txt")
      files.push_back(entry.path().string());
  }
  if (ec) return Status::Io(path + ": cannot list the folder: " + ec.message());
  std::sort(files.begin(), files.end());
  if (files.empty()) return Status::NotFound(path + ": no .txt files in the folder");
  return files;
}

std::optional<std::pair<double, double>> Span(const std::string& text) {
  const std::size_t colon = text.find(':');
  if (colon == std::string::npos) return std::nullopt;
  const auto from = ParseNumber(text.substr(0, colon));
  const auto to = ParseNumber(text.substr(colon + 1));
  if (!from || !to || *to < *from) return std::nullopt;
  return std::make_pair(*from, *to);
}

void PrintReport(const char* what, const MtImportReport& r, const Take& take, std::ostream& out) {
  char line[512];
  std::snprintf(line, sizeof line, "%s: %zu sensors at %g Hz%s%s, %zu frames (%.2f s)\n", what,
                r.sensors.size(), r.rate_hz, r.filter_profile.empty() ? "" : ", filter profile ",
                r.filter_profile.c_str(), r.frames, take.DurationS());
  out << line;
  for (const MtSensorReport& s : r.sensors) {
    std::snprintf(line, sizeof line,
                  "  %-12s %s: %zu samples, packets %llu..%llu, %zu missing (bridged), %zu after "
                  "the common end\n",
                  std::string(SegmentName(s.segment)).c_str(), s.device_id.c_str(), s.samples,
                  static_cast<unsigned long long>(s.first_counter),
                  static_cast<unsigned long long>(s.last_counter), s.missing, s.after_end);
    out << line;
  }
  for (const std::string& why : r.left_out) out << "  left out: " << why << "\n";
  SegmentSet unworn = SegmentSet::FromBits(SegmentSet::kAllBits & ~take.info.worn.bits()).value();
  if (!unworn.Empty()) out << "  not worn: " << SegmentSetNames(unworn) << "\n";
}

// The options both formats take: --map, --standing, --routine, --player; `source` for the
// take's info. A usage error is written to `err` and nullopt returned.
struct ImportSetup {
  MtSensorMap map;
  MtImportOptions options;
};
std::optional<ImportSetup> Setup(Args& args, const std::string& format, const std::string& source,
                                 std::ostream& err, int& exit_code) {
  const auto map_path = args.Option("--map");
  if (!map_path) {
    exit_code = UsageError(err, "take import: --format " + format + " needs --map", kUsage);
    return std::nullopt;
  }
  if (args.Has("--skeleton") || args.Has("--rate")) {
    exit_code = UsageError(err, "take import: --skeleton and --rate are for --format bvh", kUsage);
    return std::nullopt;
  }
  ImportSetup setup;
  if (const auto standing = args.Option("--standing")) {
    if (*standing == "none") {
      setup.options.standing.reset();
    } else if (const auto span = Span(*standing)) {
      setup.options.standing = span;
    } else {
      exit_code = UsageError(err, "take import: --standing wants FROM:TO seconds or none", kUsage);
      return std::nullopt;
    }
  }
  auto map_text = ReadWholeFile(*map_path, kMaxMtMapBytes);
  if (!map_text.ok()) {
    exit_code = Fail(err, map_text.status().message());
    return std::nullopt;
  }
  auto map = ParseMtSensorMap(*map_text, *map_path);
  if (!map.ok()) {
    exit_code = Fail(err, map.status().message());
    return std::nullopt;
  }
  setup.map = std::move(*map);
  setup.options.info.routine = args.Option("--routine").value_or("");
  setup.options.info.player = args.Option("--player").value_or("");
  setup.options.info.recorded_at = UtcNowIso8601();
  setup.options.info.source = (format + ":" + source).substr(0, kMaxInfoStringBytes);
  return setup;
}

}  // namespace

int ImportMtb(Args& args, std::ostream& out, std::ostream& err) {
  const auto in = args.Next();
  const auto out_path = args.Next();
  if (!in || !out_path || !args.Rest().empty())
    return UsageError(err, "take import: --format mtb wants IN.mtb and OUT.take", kUsage);
  int exit_code = kExitOk;
  std::optional<ImportSetup> setup = Setup(args, "mtb", *in, err, exit_code);
  if (!setup) return exit_code;
  auto bytes = ReadFileAtMost(*in, agent::xbus::kMaxMtbBytes);
  if (!bytes.ok()) return Fail(err, bytes.status().message());
  auto log = agent::xbus::ParseMtb(
      std::span(reinterpret_cast<const std::uint8_t*>(bytes->data()), bytes->size()), *in);
  if (!log.ok()) return Fail(err, log.status().message());
  std::vector<MtSeries> series;
  for (std::size_t i = 0; i < log->devices.size(); ++i) {
    const std::uint32_t bid = log->bus_ids[i];
    series.push_back(
        {*in + (bid == agent::xbus::kMasterBid ? std::string() : ", bus id " + std::to_string(bid)),
         std::move(log->devices[i])});
  }
  MtImportReport report;
  auto take = TakeFromMtSeries(std::move(series), setup->map, setup->options, &report);
  if (!take.ok()) return Fail(err, take.status().message());
  PrintReport("MT Manager log", report, *take, out);
  out << "  " << log->messages << " messages";
  if (log->skipped_bytes > 0 || log->bad_checksums > 0) {
    out << ", " << log->skipped_bytes << " bytes between them skipped, " << log->bad_checksums
        << " with a bad checksum";
  }
  if (log->out_of_order > 0) out << ", " << log->out_of_order << " samples out of order";
  if (log->bad_orientations > 0) out << ", " << log->bad_orientations << " not unit";
  out << "\n";
  if (!log->snapshots.empty()) out << "  also: " << DescribeSnapshots(log->snapshots) << "\n";
  if (auto s = WriteTakeFile(*out_path, *take); !s.ok()) return Fail(err, s.message());
  return kExitOk;
}

int ImportMtManager(Args& args, std::ostream& out, std::ostream& err) {
  std::vector<std::string> positionals;
  while (const auto p = args.Next()) positionals.push_back(*p);
  if (positionals.size() < 2)
    return UsageError(err, "take import: wants the exports and OUT.take", kUsage);
  const std::string out_path = positionals.back();
  positionals.pop_back();
  int exit_code = kExitOk;
  std::optional<ImportSetup> setup = Setup(args, "mtmanager", positionals.front(), err, exit_code);
  if (!setup) return exit_code;

  std::vector<MtFile> files;
  std::size_t total_bytes = 0;
  for (const std::string& p : positionals) {
    auto names = ExportFiles(p);
    if (!names.ok()) return Fail(err, names.status().message());
    for (const std::string& name : *names) {
      if (files.size() == kMaxMtFiles)
        return Fail(err, "more than " + std::to_string(kMaxMtFiles) + " exports");
      // Each file is read no further than what the import as a whole has left.
      const std::size_t left = kMaxMtImportBytes - total_bytes;
      auto text = ReadWholeFile(name, std::min(kMaxMtFileBytes, left));
      if (!text.ok() && left < kMaxMtFileBytes &&
          text.status().code() == ErrorCode::kInvalidArgument) {
        return Fail(err, name + ": the exports together hold more than " +
                             std::to_string(kMaxMtImportBytes) +
                             " bytes, the most one import reads");
      }
      if (!text.ok()) return Fail(err, text.status().message());
      total_bytes += text->size();
      files.push_back(MtFile{name, std::move(*text)});
    }
  }
  MtImportReport report;
  auto take = TakeFromMtManager(files, setup->map, setup->options, &report);
  if (!take.ok()) return Fail(err, take.status().message());
  PrintReport("MT Manager exports", report, *take, out);
  if (auto s = WriteTakeFile(out_path, *take); !s.ok()) return Fail(err, s.message());
  return kExitOk;
}

}  // namespace emotion::ctl
