// Xsens MT Manager's text exports in (docs/take-format.md, "MT Manager in"): one file a sensor,
// `//` header lines, then tab-separated columns with the packet counter and an orientation as a
// quaternion, a rotation matrix or Euler angles; a map from device id to body segment (our own
// small format, or OpenSim's myIMUMappings.xml) says which sensor sat where.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "emotion/take.h"

namespace emotion {

// Bounds on an untrusted export: bytes a line, a file, an import and a map; columns, samples a
// file, files an import.
inline constexpr std::size_t kMaxMtLineBytes = 64 * 1024;
inline constexpr std::size_t kMaxMtFileBytes = std::size_t{512} << 20;
inline constexpr std::size_t kMaxMtImportBytes = std::size_t{1} << 30;  // all the files together
inline constexpr std::size_t kMaxMtMapBytes = 1 << 20;
inline constexpr std::size_t kMaxMtColumns = 512;
inline constexpr std::size_t kMaxMtSamples = 2'000'000;  // 5.5 hours at 100 Hz
inline constexpr std::size_t kMaxMtFiles = 64;
// The longest run of missing packets the import bridges (by slerp) inside a recording: 2 s at
// 100 Hz. A longer gap is refused, naming the file and the counters either side.
inline constexpr std::uint64_t kMaxMtGapPackets = 200;

// Which device sat on which segment. Device ids are eight hexadecimal digits, kept in upper case.
struct MtSensorMap {
  std::vector<std::pair<std::string, Segment>> sensors;
  // Devices the map names for something that is not one of our segments (OpenSim's calcn_r_imu, a
  // foot), with that name: they are left out of the take.
  std::vector<std::pair<std::string, std::string>> ignored;
  std::optional<Segment> SegmentOf(std::string_view device_id) const;
};

// Our format: one `DEVICE_ID SEGMENT` a line ("00B42279 pelvis"), `#` comments, blank lines. Or,
// when the text starts with `<`, OpenSim's XsensDataReaderSettings: each ExperimentalSensor's
// name ("_00B42279") and name_in_model ("pelvis_imu", ImuSegment below). Errors name the file and
// line: "map.txt:3: 'elbow_l' is not a segment (expected one of pelvis, chest, ...)".
Result<MtSensorMap> ParseMtSensorMap(std::string_view text, std::string_view file_name);

// The segment OpenSim's IMU names stand for: pelvis_imu, torso_imu, humerus_l_imu,
// radius_l_imu / ulna_l_imu, femur_l_imu, tibia_l_imu (and _r); nullopt for any other.
std::optional<Segment> ImuSegment(std::string_view imu_name);

// One sensor's export. `orientation` maps sensor coordinates to the sensor's world (Xsens' local
// earth frame: Z up, heading wherever the magnetic field put it).
struct MtExport {
  std::string device_id;               // from the file name: "MT_012005D6_009-001_00B421E6.txt"
  double rate_hz = 0;                  // "// Update Rate: 100.0Hz"
  std::string filter_profile;          // "// Filter Profile: human (46.1)", or empty
  std::string orientation_kind;        // "quaternion", "matrix" or "euler": the columns read
  std::vector<std::uint64_t> counter;  // PacketCounter, unwrapped past 65535, increasing
  std::vector<Quat> orientation;
  std::size_t missing = 0;  // packets missing between the first and the last counter
};

// Parses one export. Errors name the file and line, and the column where there is one:
// "MT_..._00B421E6.txt:9, column 18 (Mat[1][1]): 'x' is not a number".
Result<MtExport> ParseMtManagerExport(std::string_view text, std::string_view file_name);

struct MtFile {
  std::string name;  // a path or file name; the device id is read from it
  std::string text;
};

struct MtImportOptions {
  TakeInfo info;  // routine, player, recorded_at, source; the rate and worn set come from the files
  // A full reset from the frames in [from, to] s, where the person stands upright with the arms
  // hanging (StandingPose::kArmsDown, calibration.h): how a sensor sits on its segment is unknown
  // until then. nullopt keeps each sensor's own frame as its segment's (a mounting already known).
  std::optional<std::pair<double, double>> standing = std::make_pair(0.0, 1.0);
};

struct MtSensorReport {
  std::string device_id;
  std::string file;
  Segment segment = Segment::kPelvis;
  std::size_t samples = 0;
  std::size_t missing = 0;    // packets missing inside the file, bridged by slerp
  std::size_t after_end = 0;  // samples after the last frame every sensor has, left out
  std::uint64_t first_counter = 0, last_counter = 0;  // as unwrapped
};

struct MtImportReport {
  std::vector<MtSensorReport> sensors;  // in segment order
  // Files left out, with why: a device the map does not name, or names for no segment.
  std::vector<std::string> left_out;
  double rate_hz = 0;
  std::string filter_profile;
  std::size_t frames = 0;
};

// The take of several sensors' exports: one frame a packet counter from the first every sensor
// has to the last every sensor has, time (counter - first) / rate; a sensor's missing packets
// are slerped across (at most kMaxMtGapPackets in a row). Segments no file maps to are unworn
// (docs/conventions.md §11); the pelvis must be mapped. Fails when the files disagree on the rate,
// two map to one segment, or their counters do not overlap.
Result<Take> TakeFromMtManager(std::span<const MtFile> files, const MtSensorMap& map,
                               const MtImportOptions& options, MtImportReport* report = nullptr);

// One sensor's samples, read from wherever they were ("walk.mtb, bus id 3" names it in
// messages and in the report's `file`).
struct MtSeries {
  std::string source;
  MtExport samples;
};
// The same from samples already read (an .mtb log's, capture-agent/sources/xsens/mtb.h): each
// series' counters increasing, as many as its orientations, which are unit.
Result<Take> TakeFromMtSeries(std::vector<MtSeries> series, const MtSensorMap& map,
                              const MtImportOptions& options, MtImportReport* report = nullptr);

}  // namespace emotion
