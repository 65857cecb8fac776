// CSV interchange for takes (docs/take-format.md, "CSV").
#include "emotion/take_csv.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>
#include <vector>

#include "emotion/take_file.h"
#include "text_fields.h"

namespace emotion {
namespace {

constexpr std::size_t kColumns = 2 + 4 * kSegmentCount;

std::vector<std::string> HeaderColumns() {
  std::vector<std::string> cols = {"time_s", "milestone"};
  for (Segment s : kAllSegments) {
    for (const char* c : {"_qw", "_qx", "_qy", "_qz"})
      cols.push_back(std::string(SegmentName(s)) + c);
  }
  return cols;
}

void AppendNumber(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

using text::Quoted;
using text::Trim;

// Parses one data line; `line_no` and the header's column names go into every message.
class LineParser {
 public:
  LineParser(std::size_t line_no, const std::vector<std::string>& names,
             const std::vector<std::string_view>& fields)
      : line_no_(line_no), names_(names), fields_(fields) {}

  Status Error(std::size_t col, const std::string& what) const {
    return Status::InvalidArgument("line " + std::to_string(line_no_) + ", column " +
                                   std::to_string(col + 1) + " (" + names_[col] + "): " + what);
  }

  Result<double> Number(std::size_t col) const {
    const auto v = text::WholeNumber(Trim(fields_[col]));
    if (!v) return Error(col, Quoted(fields_[col]) + " is not a number");
    if (!std::isfinite(*v)) return Error(col, Quoted(fields_[col]) + " is not a finite number");
    return *v;
  }

  Result<std::uint32_t> Milestone(std::size_t col) const {
    const std::string_view text = Trim(fields_[col]);
    std::uint32_t v = 0;
    const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || r.ec != std::errc() || r.ptr != text.data() + text.size()) {
      return Error(col, Quoted(fields_[col]) + " is not a non-negative integer");
    }
    if (v > kMaxMilestones) {
      return Error(
          col, Quoted(fields_[col]) + " is above the limit of " + std::to_string(kMaxMilestones));
    }
    return v;
  }

  // The quaternion in columns col..col+3 (CheckedUnit).
  Result<Quat> Quaternion(std::size_t col) const {
    double c[4];
    for (int i = 0; i < 4; ++i) {
      auto v = Number(col + i);
      if (!v.ok()) return v.status();
      c[i] = *v;
    }
    auto q = CheckedUnit(Quat(c[0], c[1], c[2], c[3]));
    if (!q.ok()) {
      std::string text;
      for (int i = 0; i < 4; ++i) text += (i ? "," : "") + std::string(Trim(fields_[col + i]));
      return Error(col, Quoted(text) + ": " + q.status().message());
    }
    return q;
  }

 private:
  std::size_t line_no_;
  const std::vector<std::string>& names_;
  const std::vector<std::string_view>& fields_;
};

}  // namespace

std::string CsvHeader() {
  std::string out;
  for (const std::string& c : HeaderColumns()) out += (out.empty() ? "" : ",") + c;
  return out;
}

void AppendCsvRows(std::span<const Frame> frames, std::string& out, SegmentSet worn) {
  for (const Frame& f : frames) {
    AppendNumber(out, f.time_s);
    out += ',';
    out += std::to_string(f.milestone);
    for (Segment s : kAllSegments) {
      if (!worn.Has(s)) {
        out += ",,,,";
        continue;
      }
      const Quat& q = f.pose[Index(s)];
      for (double v : {q.w, q.x, q.y, q.z}) {
        out += ',';
        AppendNumber(out, v);
      }
    }
    out += '\n';
  }
}

std::string TakeToCsv(const Take& take) {
  std::string out = CsvHeader();
  out += '\n';
  AppendCsvRows(take.frames, out, take.info.worn);
  return out;
}

Result<Take> TakeFromCsv(std::string_view text, const TakeInfo& info) {
  if (Status s = ValidateInfo(info); !s.ok()) return s;
  // A byte order mark, as spreadsheet programs write, is not part of the header.
  if (text.starts_with("\xEF\xBB\xBF")) text.remove_prefix(3);
  std::vector<std::string_view> lines;
  for (std::size_t start = 0; start < text.size();) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (line.ends_with('\r')) line.remove_suffix(1);
    lines.push_back(line);
    start = end + 1;
  }
  // Blank lines at the very end (after the final newline) are allowed; elsewhere they are not.
  while (!lines.empty() && lines.back().empty()) lines.pop_back();
  if (lines.empty())
    return Status::InvalidArgument("line 1: the text is empty; expected the header");

  const std::vector<std::string> names = HeaderColumns();
  const std::vector<std::string_view> header = text::Split(lines[0], ',');
  for (std::size_t c = 0; c < std::min(header.size(), names.size()); ++c) {
    if (header[c] != names[c]) {
      return Status::InvalidArgument("line 1, column " + std::to_string(c + 1) + ": header says " +
                                     Quoted(header[c]) + ", expected '" + names[c] + "'");
    }
  }
  if (header.size() != names.size()) {
    return Status::InvalidArgument("line 1: the header has " + std::to_string(header.size()) +
                                   " columns, expected " + std::to_string(names.size()) +
                                   " (time_s, milestone, then 4 per segment)");
  }

  Take take;
  take.info = info;
  take.frames.reserve(lines.size() - 1);
  // The first data line says which segments were worn: an unworn one's four cells are empty there
  // and on every other line (docs/take-format.md, "CSV").
  std::optional<SegmentSet> worn;
  double previous = 0;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const std::size_t line_no = i + 1;
    if (lines[i].empty()) {
      return Status::InvalidArgument("line " + std::to_string(line_no) +
                                     " is empty; blank lines are allowed only at the end");
    }
    const std::vector<std::string_view> fields = text::Split(lines[i], ',');
    if (fields.size() != kColumns) {
      return Status::InvalidArgument("line " + std::to_string(line_no) + ": " +
                                     std::to_string(fields.size()) + " columns, expected " +
                                     std::to_string(kColumns));
    }
    const LineParser p(line_no, names, fields);
    Frame f;
    auto time = p.Number(0);
    if (!time.ok()) return time.status();
    if (*time < 0) return p.Error(0, Quoted(fields[0]) + " is negative");
    if (*time < previous) {
      std::string prev;
      AppendNumber(prev, previous);
      return p.Error(0, Quoted(fields[0]) + " is before the previous line's " + prev);
    }
    f.time_s = previous = *time;
    auto milestone = p.Milestone(1);
    if (!milestone.ok()) return milestone.status();
    f.milestone = *milestone;
    SegmentSet line_worn;
    for (Segment s : kAllSegments) {
      const std::size_t col = 2 + 4 * Index(s);
      const bool empty = std::all_of(fields.begin() + col, fields.begin() + col + 4,
                                     [](std::string_view v) { return Trim(v).empty(); });
      if (!worn.has_value() ? empty : !worn->Has(s)) {
        if (!empty) {
          return p.Error(
              col, "holds a value, but the segment is not worn (its cells are empty on line 2)");
        }
        continue;
      }
      if (empty && worn.has_value()) {
        return p.Error(col, "is empty, but the segment is worn (its cells hold values on line 2)");
      }
      line_worn.Add(s);
      auto q = p.Quaternion(col);
      if (!q.ok()) return q.status();
      f.pose[Index(s)] = *q;
    }
    if (!worn.has_value()) {
      worn = line_worn;
      if (!worn->Has(Segment::kPelvis)) {
        return p.Error(
            2, "is empty: the pelvis is always worn, every other segment is measured from it");
      }
    }
    take.frames.push_back(f);
  }
  if (worn.has_value()) take.info.worn = *worn;

  const double step = text::MedianPositiveStep(take.frames);
  if (step > 0) {
    const double rate = 1.0 / step;
    if (!(rate <= kMaxRateHz)) {
      char text[32];
      std::snprintf(text, sizeof text, "%g", step);
      return Status::InvalidArgument("the median time step of " + std::string(text) +
                                     " s gives a rate above " + "the limit of " +
                                     std::to_string(int(kMaxRateHz)) + " Hz");
    }
    take.info.rate_hz = rate;
  }
  return take;
}

}  // namespace emotion
