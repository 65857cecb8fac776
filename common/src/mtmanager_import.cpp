// Xsens MT Manager's text exports in (docs/take-format.md, "MT Manager in").
#include "emotion/mtmanager_import.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <map>

#include "emotion/calibration.h"
#include "emotion/counter_unwrap.h"
#include "text_fields.h"

namespace emotion {
namespace {

constexpr std::uint64_t kCounterWrap = 65536;  // PacketCounter is a u16 on the wire
// How far a matrix may be from a rotation (each entry of R^T R - I, and det R - 1): the exports
// print six decimals, so a rotation's own rounding is about 1e-6.
constexpr double kRotationTolerance = 1e-3;

using text::Quoted;
using text::Trim;

std::string Upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  }
  return out;
}

bool IsDeviceId(std::string_view s) {
  return s.size() == 8 && std::all_of(s.begin(), s.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F');
         });
}

std::string SegmentNameList() {
  std::string out;
  for (Segment s : kAllSegments) out += (out.empty() ? "" : ", ") + std::string(SegmentName(s));
  return out;
}

// Splits text into lines (\n or \r\n), each with its 1-based number; fails on an overlong line.
class Lines {
 public:
  Lines(std::string_view text, std::string_view file) : text_(text), file_(file) {}
  // The next line, or nullopt at the end; *error is set for a line longer than kMaxMtLineBytes.
  std::optional<std::string_view> Next(Status* error) {
    if (at_ >= text_.size()) return std::nullopt;
    std::size_t end = text_.find('\n', at_);
    if (end == std::string_view::npos) end = text_.size();
    std::string_view line = text_.substr(at_, end - at_);
    at_ = end + 1;
    ++number_;
    if (line.ends_with('\r')) line.remove_suffix(1);
    if (line.size() > kMaxMtLineBytes) {
      *error =
          Status::InvalidArgument(Where() + ": the line is " + std::to_string(line.size()) +
                                  " bytes long; the limit is " + std::to_string(kMaxMtLineBytes));
      return std::nullopt;
    }
    return line;
  }
  std::string Where() const { return std::string(file_) + ":" + std::to_string(number_); }

 private:
  std::string_view text_;
  std::string_view file_;
  std::size_t at_ = 0;
  std::size_t number_ = 0;
};

// Where the orientation is in a header row: the columns of one of the three kinds.
struct Columns {
  std::size_t counter = 0;
  std::string kind;               // "quaternion", "matrix", "euler"
  std::vector<std::size_t> cols;  // q0..q3; Mat row-major (1,1),(1,2),...,(3,3); roll, pitch, yaw
};

Result<Columns> FindColumns(const std::vector<std::string_view>& header, const std::string& where) {
  std::map<std::string, std::size_t, std::less<>> index;
  for (std::size_t c = 0; c < header.size(); ++c) {
    const std::string name(Trim(header[c]));
    if (!name.empty() && !index.emplace(name, c).second) {
      return Status::InvalidArgument(where + ", column " + std::to_string(c + 1) + ": the column " +
                                     Quoted(name) + " comes twice");
    }
  }
  Columns out;
  const auto counter = index.find("PacketCounter");
  if (counter == index.end()) {
    return Status::InvalidArgument(where +
                                   ": no PacketCounter column; export with it, so that "
                                   "dropped packets can be told and time kept right");
  }
  out.counter = counter->second;
  const auto all = [&](std::initializer_list<const char*> names) {
    std::vector<std::size_t> cols;
    for (const char* n : names) {
      const auto it = index.find(n);
      if (it == index.end()) return std::vector<std::size_t>();
      cols.push_back(it->second);
    }
    return cols;
  };
  if (auto q = all({"Quat_q0", "Quat_q1", "Quat_q2", "Quat_q3"}); !q.empty()) {
    out.kind = "quaternion";
    out.cols = std::move(q);
  } else if (auto m = all({"Mat[1][1]", "Mat[1][2]", "Mat[1][3]", "Mat[2][1]", "Mat[2][2]",
                           "Mat[2][3]", "Mat[3][1]", "Mat[3][2]", "Mat[3][3]"});
             !m.empty()) {
    out.kind = "matrix";
    out.cols = std::move(m);
  } else if (auto e = all({"Roll", "Pitch", "Yaw"}); !e.empty()) {
    out.kind = "euler";
    out.cols = std::move(e);
  } else {
    return Status::InvalidArgument(where +
                                   ": no orientation columns; expected Quat_q0..Quat_q3, "
                                   "the nine Mat[i][j], or Roll, Pitch and Yaw");
  }
  return out;
}

// One data row's cells, with the place of each for messages.
class Row {
 public:
  Row(const std::string& where, const std::vector<std::string_view>& header,
      const std::vector<std::string_view>& fields)
      : where_(where), header_(header), fields_(fields) {}

  Status Error(std::size_t col, const std::string& what) const {
    return Status::InvalidArgument(where_ + ", column " + std::to_string(col + 1) + " (" +
                                   std::string(Trim(header_[col])) + "): " + what);
  }
  bool Empty(std::size_t col) const { return Trim(fields_[col]).empty(); }
  Result<double> Number(std::size_t col) const {
    const auto v = text::WholeNumber(Trim(fields_[col]));
    if (!v) return Error(col, Quoted(fields_[col]) + " is not a number");
    if (!std::isfinite(*v)) return Error(col, Quoted(fields_[col]) + " is not a finite number");
    return *v;
  }
  Result<std::uint64_t> Counter(std::size_t col) const {
    const std::string_view text = Trim(fields_[col]);
    std::uint64_t v = 0;
    const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || r.ec != std::errc() || r.ptr != text.data() + text.size() ||
        v >= kCounterWrap) {
      return Error(col, Quoted(fields_[col]) + " is not a packet counter (an integer 0..65535)");
    }
    return v;
  }

 private:
  const std::string& where_;
  const std::vector<std::string_view>& header_;
  const std::vector<std::string_view>& fields_;
};

Result<Quat> RowOrientation(const Row& row, const Columns& c) {
  std::array<double, 9> v{};
  for (std::size_t i = 0; i < c.cols.size(); ++i) {
    auto x = row.Number(c.cols[i]);
    if (!x.ok()) return x.status();
    v[i] = *x;
  }
  if (c.kind == "quaternion") {
    auto q = CheckedUnit(Quat(v[0], v[1], v[2], v[3]));
    if (!q.ok()) return row.Error(c.cols[0], q.status().message());
    return q;
  }
  if (c.kind == "euler") {
    for (std::size_t i = 0; i < 3; ++i) {
      const double limit = i == 1 ? 90.0 : 180.0;
      if (std::abs(v[i]) > limit + 1e-6) {
        char text[64];
        std::snprintf(text, sizeof text, "%g degrees is outside %g..%g", v[i], -limit, limit);
        return row.Error(c.cols[i], text);
      }
    }
    // Xsens' Euler angles are ours (docs/conventions.md §4): q = Rz(yaw) Ry(pitch) Rx(roll).
    return QuatFromEuler(EulerDeg{v[2], v[1], v[0]});
  }
  // A rotation matrix, R(i,j) = v[3(i-1) + (j-1)], mapping sensor to world coordinates.
  const auto r = [&](int i, int j) {
    return v[3 * static_cast<std::size_t>(i) + static_cast<std::size_t>(j)];
  };
  double worst = 0;
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) {
      double dot = 0;
      for (int k = 0; k < 3; ++k) dot += r(k, a) * r(k, b);
      worst = std::max(worst, std::abs(dot - (a == b ? 1.0 : 0.0)));
    }
  }
  const double det = r(0, 0) * (r(1, 1) * r(2, 2) - r(1, 2) * r(2, 1)) -
                     r(0, 1) * (r(1, 0) * r(2, 2) - r(1, 2) * r(2, 0)) +
                     r(0, 2) * (r(1, 0) * r(2, 1) - r(1, 1) * r(2, 0));
  if (worst > kRotationTolerance || std::abs(det - 1) > kRotationTolerance) {
    char text[96];
    std::snprintf(
        text, sizeof text,
        "the matrix is not a rotation (columns off orthonormal by %.3g, determinant %.4g)", worst,
        det);
    return row.Error(c.cols[0], text);
  }
  // glm's mat3 is column-major: m[col][row].
  glm::dmat3 m;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m[j][i] = r(i, j);
  }
  return glm::normalize(glm::quat_cast(m));
}

// "Update Rate: 100.0Hz" -> 100.
std::optional<double> RateFromHeader(std::string_view value) {
  value = Trim(value);
  if (value.ends_with("Hz")) value.remove_suffix(2);
  return text::WholeNumber(Trim(value));
}

// The device id in a file name: the last `_`-separated part before the extension that is eight
// hexadecimal digits ("MT_012005D6_009-001_00B421E6.txt" -> 00B421E6).
std::optional<std::string> DeviceIdOf(std::string_view file_name) {
  const std::size_t slash = file_name.find_last_of('/');
  if (slash != std::string_view::npos) file_name.remove_prefix(slash + 1);
  const std::size_t dot = file_name.rfind('.');
  if (dot != std::string_view::npos) file_name = file_name.substr(0, dot);
  std::optional<std::string> found;
  for (std::size_t start = 0;;) {
    const std::size_t sep = file_name.find_first_of("_-", start);
    const std::string_view part =
        file_name.substr(start, sep == std::string_view::npos ? sep : sep - start);
    if (IsDeviceId(part)) found = Upper(part);
    if (sep == std::string_view::npos) return found;
    start = sep + 1;
  }
}

std::size_t LineOf(std::string_view text, std::size_t at) {
  return 1 + static_cast<std::size_t>(
                 std::count(text.begin(), text.begin() + std::min(at, text.size()), '\n'));
}

Result<MtSensorMap> ParseOpenSimMap(std::string_view text, std::string_view file) {
  MtSensorMap map;
  const auto error = [&](std::size_t at, const std::string& what) {
    return Status::InvalidArgument(std::string(file) + ":" + std::to_string(LineOf(text, at)) +
                                   ": " + what);
  };
  // The next "<ExperimentalSensor" that is the whole tag name (a blank follows it) from `from`.
  const auto next_sensor = [&](std::size_t from) {
    constexpr std::string_view kTag = "<ExperimentalSensor";
    for (std::size_t at = text.find(kTag, from); at != std::string_view::npos;
         at = text.find(kTag, at + 1)) {
      const std::size_t after = at + kTag.size();
      if (after < text.size() &&
          std::string_view(" \t\r\n").find(text[after]) != std::string_view::npos) {
        return at;
      }
    }
    return std::string_view::npos;
  };
  std::size_t at = 0;
  std::size_t comment = text.find("<!--");  // the next comment at or after `at`, found once
  while (true) {
    // Comments may hold anything, an example sensor too: skip them.
    const std::size_t sensor = next_sensor(at);
    if (sensor == std::string_view::npos) break;
    if (comment != std::string_view::npos && comment < sensor) {
      const std::size_t end = text.find("-->", comment + 4);
      if (end == std::string_view::npos) return error(comment, "the comment is not closed");
      at = end + 3;
      comment = text.find("<!--", at);
      continue;
    }
    const std::size_t tag_end = text.find('>', sensor);
    const std::size_t close = text.find("</ExperimentalSensor>", sensor);
    if (tag_end == std::string_view::npos || close == std::string_view::npos || tag_end > close) {
      return error(sensor, "ExperimentalSensor is not closed");
    }
    const std::string_view tag = text.substr(sensor, tag_end - sensor);
    const std::size_t name_at = tag.find("name=\"");
    const std::size_t name_end =
        name_at == std::string_view::npos ? name_at : tag.find('"', name_at + 6);
    if (name_end == std::string_view::npos)
      return error(sensor, "ExperimentalSensor has no name=\"...\"");
    std::string_view device = tag.substr(name_at + 6, name_end - name_at - 6);
    if (device.starts_with('_')) device.remove_prefix(1);
    if (!IsDeviceId(device)) {
      return error(sensor,
                   Quoted(device) + " is not a device id (eight hexadecimal digits, as _00B42279)");
    }
    const std::string_view body = text.substr(tag_end + 1, close - tag_end - 1);
    const std::size_t model_at = body.find("<name_in_model>");
    const std::size_t model_end =
        model_at == std::string_view::npos ? model_at : body.find("</name_in_model>", model_at);
    if (model_end == std::string_view::npos)
      return error(sensor, "ExperimentalSensor has no name_in_model");
    const std::string imu(Trim(body.substr(model_at + 15, model_end - model_at - 15)));
    if (const auto segment = ImuSegment(imu)) {
      map.sensors.emplace_back(Upper(device), *segment);
    } else {
      map.ignored.emplace_back(Upper(device), imu);
    }
    at = close + 21;
    if (comment != std::string_view::npos && comment < at) comment = text.find("<!--", at);
  }
  return map;
}

Status CheckMap(const MtSensorMap& map, std::string_view file) {
  std::map<std::string, std::size_t> devices;
  std::array<const std::string*, kSegmentCount> by_segment{};
  for (const auto& [device, segment] : map.sensors) {
    if (!devices.emplace(device, 0).second) {
      return Status::InvalidArgument(std::string(file) + ": device " + device + " is mapped twice");
    }
    if (by_segment[Index(segment)] != nullptr) {
      return Status::InvalidArgument(std::string(file) + ": devices " +
                                     *by_segment[Index(segment)] + " and " + device +
                                     " are both on " + std::string(SegmentName(segment)));
    }
    by_segment[Index(segment)] = &device;
  }
  if (map.sensors.empty()) {
    return Status::InvalidArgument(std::string(file) +
                                   ": the map puts no sensor on any of our segments");
  }
  return Status::Ok();
}

}  // namespace

std::optional<Segment> MtSensorMap::SegmentOf(std::string_view device_id) const {
  for (const auto& [device, segment] : sensors) {
    if (device == device_id) return segment;
  }
  return std::nullopt;
}

std::optional<Segment> ImuSegment(std::string_view imu_name) {
  static constexpr std::pair<std::string_view, Segment> kNames[] = {
      {"pelvis_imu", Segment::kPelvis},       {"torso_imu", Segment::kChest},
      {"humerus_l_imu", Segment::kUpperArmL}, {"humerus_r_imu", Segment::kUpperArmR},
      {"radius_l_imu", Segment::kForearmL},   {"radius_r_imu", Segment::kForearmR},
      {"ulna_l_imu", Segment::kForearmL},     {"ulna_r_imu", Segment::kForearmR},
      {"femur_l_imu", Segment::kThighL},      {"femur_r_imu", Segment::kThighR},
      {"tibia_l_imu", Segment::kShankL},      {"tibia_r_imu", Segment::kShankR},
  };
  for (const auto& [name, segment] : kNames) {
    if (name == imu_name) return segment;
  }
  return std::nullopt;
}

Result<MtSensorMap> ParseMtSensorMap(std::string_view text, std::string_view file_name) {
  if (text.size() > kMaxMtMapBytes) {
    return Status::InvalidArgument(std::string(file_name) + ": the map is " +
                                   std::to_string(text.size()) + " bytes long; the limit is " +
                                   std::to_string(kMaxMtMapBytes));
  }
  if (text.starts_with("\xEF\xBB\xBF")) text.remove_prefix(3);
  if (Trim(text).starts_with('<')) {
    auto map = ParseOpenSimMap(text, file_name);
    if (!map.ok()) return map;
    if (Status s = CheckMap(*map, file_name); !s.ok()) return s;
    return map;
  }
  MtSensorMap map;
  Lines lines(text, file_name);
  Status error;
  while (const auto raw = lines.Next(&error)) {
    std::string_view line = raw->substr(0, raw->find('#'));
    line = Trim(line);
    if (line.empty()) continue;
    const std::size_t space = line.find_first_of(" \t");
    if (space == std::string_view::npos) {
      return Status::InvalidArgument(lines.Where() + ": " + Quoted(line) +
                                     " wants a device id and a segment");
    }
    const std::string_view device = line.substr(0, space);
    const std::string_view segment = Trim(line.substr(space));
    if (!IsDeviceId(device)) {
      return Status::InvalidArgument(lines.Where() + ": " + Quoted(device) +
                                     " is not a device id (eight hexadecimal digits, as 00B42279)");
    }
    const auto s = SegmentFromName(segment);
    if (!s) {
      return Status::InvalidArgument(lines.Where() + ": " + Quoted(segment) +
                                     " is not a segment (expected one of " + SegmentNameList() +
                                     ")");
    }
    map.sensors.emplace_back(Upper(device), *s);
    if (map.sensors.size() > kSegmentCount) {
      return Status::InvalidArgument(lines.Where() + ": more than " +
                                     std::to_string(kSegmentCount) + " sensors");
    }
  }
  if (!error.ok()) return error;
  if (Status s = CheckMap(map, file_name); !s.ok()) return s;
  return map;
}

Result<MtExport> ParseMtManagerExport(std::string_view text, std::string_view file_name) {
  MtExport out;
  const auto device = DeviceIdOf(file_name);
  if (!device) {
    return Status::InvalidArgument(std::string(file_name) +
                                   ": no device id in the file name (MT Manager "
                                   "names its exports ..._00B421E6.txt, the id last)");
  }
  out.device_id = *device;
  if (text.starts_with("\xEF\xBB\xBF")) text.remove_prefix(3);
  Lines lines(text, file_name);
  Status error;
  std::optional<std::string_view> line;
  // The `//` header: key: value lines, of which the rate and the filter profile are read.
  while ((line = lines.Next(&error)) && line->starts_with("//")) {
    const std::string_view entry = Trim(line->substr(2));
    const std::size_t colon = entry.find(':');
    if (colon == std::string_view::npos) continue;
    const std::string_view key = Trim(entry.substr(0, colon));
    const std::string_view value = Trim(entry.substr(colon + 1));
    if (key == "Update Rate") {
      const auto rate = RateFromHeader(value);
      if (!rate || !(*rate > 0 && *rate <= kMaxRateHz)) {
        return Status::InvalidArgument(lines.Where() + ": update rate " + Quoted(value) +
                                       " is not a rate in (0, 1000] Hz");
      }
      out.rate_hz = *rate;
    } else if (key == "Filter Profile") {
      out.filter_profile = std::string(value.substr(0, kMaxInfoStringBytes));
    }
  }
  if (!error.ok()) return error;
  if (!line)
    return Status::InvalidArgument(lines.Where() + ": the file ends before the column header");
  if (out.rate_hz == 0) {
    return Status::InvalidArgument(lines.Where() +
                                   ": the header has no '// Update Rate: ...Hz' line; "
                                   "export with the header");
  }
  const std::vector<std::string_view> header = text::Split(*line, '\t');
  if (header.size() > kMaxMtColumns) {
    return Status::InvalidArgument(lines.Where() + ": " + std::to_string(header.size()) +
                                   " columns; the limit is " + std::to_string(kMaxMtColumns));
  }
  auto columns = FindColumns(header, lines.Where());
  if (!columns.ok()) return columns.status();
  out.orientation_kind = columns->kind;

  CounterUnwrapper unwrap(16);  // PacketCounter is a u16 on the wire
  while ((line = lines.Next(&error))) {
    if (Trim(*line).empty()) continue;  // MT Manager ends some exports with a blank line
    const std::vector<std::string_view> fields = text::Split(*line, '\t');
    const std::string where = lines.Where();
    if (fields.size() != header.size()) {
      return Status::InvalidArgument(where + ": " + std::to_string(fields.size()) +
                                     " columns, the header has " + std::to_string(header.size()));
    }
    const Row row(where, header, fields);
    auto raw = row.Counter(columns->counter);
    if (!raw.ok()) return raw.status();
    const std::optional<std::uint64_t> previous = unwrap.last();
    const std::optional<std::uint64_t> next = unwrap.Next(*raw);
    if (!next) {
      const std::uint64_t before = *previous % unwrap.modulus();
      std::string what = "packet " + std::to_string(*raw);
      if (*raw == before) {
        what += " comes twice in a row";
      } else if (*raw > before) {  // forward, but too far to tell from a step back
        what += " comes " + std::to_string(*raw - before) + " packets after packet " +
                std::to_string(before) + ": half the counter's range or more, not one that follows";
      } else {
        what += " comes after packet " + std::to_string(before);
      }
      return row.Error(columns->counter, what);
    }
    const std::uint64_t counter = *next;
    if (out.counter.size() == kMaxMtSamples) {
      return Status::InvalidArgument(where + ": more than " + std::to_string(kMaxMtSamples) +
                                     " samples");
    }
    // A row without an orientation (a packet that carried none) counts as a missing packet.
    if (std::all_of(columns->cols.begin(), columns->cols.end(),
                    [&](std::size_t c) { return row.Empty(c); })) {
      continue;
    }
    auto q = RowOrientation(row, *columns);
    if (!q.ok()) return q.status();
    if (!out.counter.empty()) out.missing += counter - out.counter.back() - 1;
    out.counter.push_back(counter);
    out.orientation.push_back(*q);
  }
  if (!error.ok()) return error;
  if (out.counter.empty())
    return Status::InvalidArgument(std::string(file_name) + ": no samples with an orientation");
  return out;
}

Result<Take> TakeFromMtManager(std::span<const MtFile> files, const MtSensorMap& map,
                               const MtImportOptions& options, MtImportReport* report) {
  if (files.empty()) return Status::InvalidArgument("no MT Manager exports given");
  if (files.size() > kMaxMtFiles) {
    return Status::InvalidArgument(std::to_string(files.size()) + " files; the limit is " +
                                   std::to_string(kMaxMtFiles));
  }
  std::vector<MtSeries> series;
  series.reserve(files.size());
  for (const MtFile& f : files) {
    auto e = ParseMtManagerExport(f.text, f.name);
    if (!e.ok()) return e.status();
    series.push_back({f.name, std::move(*e)});
  }
  return TakeFromMtSeries(std::move(series), map, options, report);
}

Result<Take> TakeFromMtSeries(std::vector<MtSeries> series, const MtSensorMap& map,
                              const MtImportOptions& options, MtImportReport* report) {
  if (series.empty()) return Status::InvalidArgument("no sensors given");
  if (series.size() > kMaxMtFiles) {
    return Status::InvalidArgument(std::to_string(series.size()) + " sensors; the limit is " +
                                   std::to_string(kMaxMtFiles));
  }
  MtImportReport local;
  MtImportReport& r = report ? *report : local;
  r = MtImportReport();
  std::array<std::optional<MtExport>, kSegmentCount> by_segment;
  std::array<std::string, kSegmentCount> file_of;
  for (MtSeries& f : series) {
    MtExport& e = f.samples;
    if (e.counter.empty())
      return Status::InvalidArgument(f.source + ": device " + e.device_id + " has no samples");
    if (e.counter.size() != e.orientation.size()) {
      return Status::InvalidArgument(f.source + ": device " + e.device_id + " has " +
                                     std::to_string(e.counter.size()) + " counters for " +
                                     std::to_string(e.orientation.size()) + " orientations");
    }
    const auto segment = map.SegmentOf(e.device_id);
    if (!segment) {
      const auto ignored = std::find_if(map.ignored.begin(), map.ignored.end(),
                                        [&](const auto& i) { return i.first == e.device_id; });
      r.left_out.push_back(f.source + ": device " + e.device_id +
                           (ignored != map.ignored.end()
                                ? " (" + ignored->second + ") is on no segment of ours"
                                : " is not in the map"));
      continue;
    }
    auto& slot = by_segment[Index(*segment)];
    if (slot) {
      return Status::InvalidArgument(f.source + ": device " + e.device_id + " comes twice (also " +
                                     file_of[Index(*segment)] + ")");
    }
    if (r.rate_hz == 0) {
      r.rate_hz = e.rate_hz;
      r.filter_profile = e.filter_profile;
    } else if (e.rate_hz != r.rate_hz) {
      char text[64];
      std::snprintf(text, sizeof text, ": update rate %g Hz, but ", e.rate_hz);
      char theirs[32];
      std::snprintf(theirs, sizeof theirs, " has %g Hz", r.rate_hz);
      return Status::InvalidArgument(f.source + text + r.sensors.front().file + theirs);
    }
    file_of[Index(*segment)] = f.source;
    MtSensorReport s;
    s.device_id = e.device_id;
    s.file = f.source;
    s.segment = *segment;
    s.samples = e.counter.size();
    s.missing = e.missing;
    s.first_counter = e.counter.front();
    s.last_counter = e.counter.back();
    r.sensors.push_back(s);
    slot = std::move(e);
  }
  // Each file is unwrapped from its own first packet: one that began after the counter wrapped,
  // while another began before, is a wrap (65536 packets) behind it. Put it after.
  std::uint64_t latest_first = 0;
  for (const MtSensorReport& s : r.sensors) latest_first = std::max(latest_first, s.first_counter);
  for (MtSensorReport& s : r.sensors) {
    if (s.first_counter + kCounterWrap / 2 > latest_first) continue;
    MtExport& e = *by_segment[Index(s.segment)];
    for (std::uint64_t& c : e.counter) c += kCounterWrap;
    s.first_counter = e.counter.front();
    s.last_counter = e.counter.back();
  }
  std::sort(r.sensors.begin(), r.sensors.end(),
            [](const MtSensorReport& a, const MtSensorReport& b) {
              return Index(a.segment) < Index(b.segment);
            });
  if (r.sensors.empty())
    return Status::InvalidArgument("none of the files' devices is on a segment of the map");

  Take take;
  take.info = options.info;
  take.info.rate_hz = r.rate_hz;
  take.info.worn = SegmentSet();
  std::uint64_t first = 0, last = UINT64_MAX;
  for (const MtSensorReport& s : r.sensors) {
    take.info.worn.Add(s.segment);
    first = std::max(first, s.first_counter);
    last = std::min(last, s.last_counter);
  }
  if (Status s = ValidateInfo(take.info); !s.ok()) return s;
  if (first > last) {
    return Status::InvalidArgument("the sensors' packet counters do not overlap: one starts at " +
                                   std::to_string(first) + ", after another ends at " +
                                   std::to_string(last));
  }
  // Each sensor's bridge over its missing packets is checked before any frame is made.
  for (const MtSensorReport& s : r.sensors) {
    const MtExport& e = *by_segment[Index(s.segment)];
    for (std::size_t i = 1; i < e.counter.size(); ++i) {
      if (e.counter[i] - e.counter[i - 1] - 1 > kMaxMtGapPackets) {
        return Status::InvalidArgument(
            s.file + ": packets " + std::to_string(e.counter[i - 1] % kCounterWrap) + " to " +
            std::to_string(e.counter[i] % kCounterWrap) + " are " +
            std::to_string(e.counter[i] - e.counter[i - 1] - 1) +
            " missing in a row; the import bridges at most " + std::to_string(kMaxMtGapPackets));
      }
    }
  }
  const std::uint64_t count = last - first + 1;
  if (count > kMaxMtSamples) {
    return Status::InvalidArgument("the sensors' common packets span " + std::to_string(count) +
                                   " frames; the limit is " + std::to_string(kMaxMtSamples));
  }
  take.frames.reserve(static_cast<std::size_t>(count));
  std::array<std::size_t, kSegmentCount>
      cursor{};  // per sensor: its last sample at or before the frame
  for (std::uint64_t c = first; c <= last; ++c) {
    Pose global = IdentityPose();
    for (const MtSensorReport& s : r.sensors) {
      const MtExport& e = *by_segment[Index(s.segment)];
      std::size_t& i = cursor[Index(s.segment)];
      while (i + 1 < e.counter.size() && e.counter[i + 1] <= c) ++i;
      if (e.counter[i] == c || i + 1 == e.counter.size()) {
        global[Index(s.segment)] = e.orientation[i];
      } else {
        const double t = static_cast<double>(c - e.counter[i]) /
                         static_cast<double>(e.counter[i + 1] - e.counter[i]);
        global[Index(s.segment)] = Slerp(e.orientation[i], e.orientation[i + 1], t);
      }
    }
    CarryUnworn(take.info.worn, global);
    Frame f;
    f.time_s = static_cast<double>(c - first) / r.rate_hz;
    f.pose = ToRelative(global);
    KeepWorn(take.info.worn, f.pose);  // exactly the identity, not to rounding
    take.frames.push_back(f);
  }
  for (MtSensorReport& s : r.sensors) {
    const MtExport& e = *by_segment[Index(s.segment)];
    s.after_end = static_cast<std::size_t>(std::count_if(
        e.counter.begin(), e.counter.end(), [&](std::uint64_t c) { return c > last; }));
  }
  r.frames = take.frames.size();
  if (options.standing) {
    auto reset = WithStandingReset(take, options.standing->first, options.standing->second,
                                   StandingPose::kArmsDown);
    if (!reset.ok()) return reset.status();
    take = std::move(*reset);
  }
  return take;
}

}  // namespace emotion
