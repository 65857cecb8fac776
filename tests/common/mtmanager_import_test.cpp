// MT Manager exports in (docs/take-format.md, "MT Manager in"): OpenSim's OpenSense recording of
// eight real MTw, the three orientation kinds, packet counters with gaps and wraps, the maps, and
// the errors of bad files.
#include "emotion/mtmanager_import.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "emotion/take_file.h"
#include "real_motion.h"

namespace emotion {
namespace {

const char* const kDevices[] = {"00B421E6", "00B421ED", "00B421EE", "00B421EF",
                                "00B42268", "00B42279", "00B4227C", "00B4227D"};

std::string ExportName(const std::string& device) {
  return "MT_012005D6_009-001_" + device + ".txt";
}

std::vector<MtFile> RealFiles() {
  std::vector<MtFile> files;
  for (const char* d : kDevices) {
    const std::string path = testing::OpenSenseMtwDir() + "/" + ExportName(d);
    files.push_back(MtFile{path, testing::ReadFileText(path)});
  }
  return files;
}

MtSensorMap RealMap() {
  const std::string path = testing::OpenSenseMtwDir() + "/myIMUMappings.xml";
  auto map = ParseMtSensorMap(testing::ReadFileText(path), "myIMUMappings.xml");
  REQUIRE(map.ok());
  return *map;
}

// The relative flexion of a hinge child about the body's left-right axis, in degrees: the pitch
// of its relative orientation (conventions §4), the knee's bend negative.
double PitchDeg(const Quat& q) { return EulerFromQuat(q).pitch; }

// A small export of `rows` given as (counter, matrix row-major); the header as MT Manager writes
// it.
std::string MatrixExport(const std::vector<std::pair<int, std::array<double, 9>>>& rows,
                         const std::string& rate = "100.0Hz") {
  std::ostringstream o;
  o << "// Start Time: Unknown\r\n// Update Rate: " << rate
    << "\r\n// Filter Profile: human (46.1)\r\n"
    << "PacketCounter\tSampleTimeFine\tAcc_X\tMat[1][1]\tMat[2][1]\tMat[3][1]\tMat[1][2]\tMat[2][2]"
       "\t"
       "Mat[3][2]\tMat[1][3]\tMat[2][3]\tMat[3][3]\r\n";
  for (const auto& [counter, m] : rows) {
    char c[8];
    std::snprintf(c, sizeof c, "%05d", counter);
    o << c << "\t\t0.1";
    for (int col = 0; col < 3; ++col) {
      for (int row = 0; row < 3; ++row) o << "\t" << m[static_cast<std::size_t>(3 * row + col)];
    }
    o << "\r\n";
  }
  return o.str();
}

constexpr std::array<double, 9> kIdentity = {1, 0, 0, 0, 1, 0, 0, 0, 1};
// 90 degrees about Z: x -> y.
constexpr std::array<double, 9> kTurnZ90 = {0, -1, 0, 1, 0, 0, 0, 0, 1};

std::vector<std::pair<int, std::array<double, 9>>> Counters(int from, int to) {
  std::vector<std::pair<int, std::array<double, 9>>> rows;
  for (int c = from; c <= to; ++c) rows.emplace_back(c % 65536, kIdentity);
  return rows;
}

Status ExportError(const std::string& text, const std::string& name = ExportName("00B42279")) {
  return ParseMtManagerExport(text, name).status();
}

TEST_CASE(
    "OpenSense's eight MTw: six on our segments, the feet left out, 100 Hz, standing then walking",
    "[mtmanager][real]") {
  MtImportReport report;
  auto take = TakeFromMtManager(RealFiles(), RealMap(), MtImportOptions(), &report);
  REQUIRE(take.ok());
  CHECK(report.rate_hz == 100);
  CHECK(report.filter_profile == "human (46.1)");
  REQUIRE(report.sensors.size() == 6);
  CHECK(report.left_out.size() == 2);
  CHECK(take->info.worn == *ParseSegmentSet("pelvis,chest,thigh_l,shank_l,thigh_r,shank_r"));
  // Every file starts at packet 472; the shortest (the left femur's) ends at 2923.
  CHECK(take->frames.size() == 2923 - 472 + 1);
  CHECK(take->frames.back().time_s == Approx((2923 - 472) / 100.0));
  for (const MtSensorReport& s : report.sensors) {
    CHECK(s.first_counter == 472);
    CHECK(s.missing == 0);
  }
  const auto pelvis =
      std::find_if(report.sensors.begin(), report.sensors.end(),
                   [](const MtSensorReport& s) { return s.segment == Segment::kPelvis; });
  REQUIRE(pelvis != report.sensors.end());
  CHECK(pelvis->device_id == "00B42279");
  CHECK(pelvis->after_end == 2964 - 2923);

  // The arms are not worn: identity in every frame.
  for (const Frame& f : take->frames) {
    for (Segment s :
         {Segment::kUpperArmL, Segment::kForearmL, Segment::kUpperArmR, Segment::kForearmR}) {
      REQUIRE(f.pose[Index(s)] == Identity());
    }
  }
  // Standing: every joint within a degree of the origin pose's in the reset's own second, and
  // within 3 degrees (the person sways) until the walk begins.
  for (const Frame& f : take->frames) {
    if (f.time_s > 4.0) break;
    for (Segment s : {Segment::kChest, Segment::kThighL, Segment::kShankL, Segment::kThighR,
                      Segment::kShankR}) {
      INFO(SegmentName(s) << " at " << f.time_s << " s");
      REQUIRE(GeodesicAngleDeg(f.pose[Index(s)], Identity()) < (f.time_s <= 1.0 ? 1.0 : 3.0));
    }
  }
  // Walking (after about 5 s): the knees bend to 40-70 degrees in swing and the hips flex to
  // 15-40 degrees, on both sides, as in any adult's gait.
  double knee_l = 0, knee_r = 0, hip_l = 0, hip_r = 0;
  for (const Frame& f : take->frames) {
    if (f.time_s < 5.0) continue;
    knee_l = std::max(knee_l, -PitchDeg(f.pose[Index(Segment::kShankL)]));
    knee_r = std::max(knee_r, -PitchDeg(f.pose[Index(Segment::kShankR)]));
    hip_l = std::max(hip_l, PitchDeg(f.pose[Index(Segment::kThighL)]));
    hip_r = std::max(hip_r, PitchDeg(f.pose[Index(Segment::kThighR)]));
  }
  CHECK(knee_l > 40);
  CHECK(knee_l < 70);
  CHECK(knee_r > 40);
  CHECK(knee_r < 70);
  CHECK(hip_l > 15);
  CHECK(hip_l < 40);
  CHECK(hip_r > 15);
  CHECK(hip_r < 40);

  // Written and read back: a take file of version 4 that keeps the worn set.
  const std::string bytes = EncodeTake(*take);
  CHECK(bytes[8] == 4);
  auto back = DecodeTake(bytes);
  REQUIRE(back.ok());
  CHECK(back->info.worn == take->info.worn);
  CHECK(back->frames.size() == take->frames.size());
}

TEST_CASE("our own map format reads as OpenSim's does", "[mtmanager]") {
  auto ours = ParseMtSensorMap(
      "# OpenSense example\n00B42279 pelvis\n00b42268 chest   # lower case is fine\n"
      "00B421EE thigh_l\n00B421ED shank_l\n00B4227C thigh_r\n00B4227D shank_r\n\n",
      "map.txt");
  REQUIRE(ours.ok());
  const MtSensorMap xml = RealMap();
  CHECK(xml.ignored.size() == 2);
  for (const auto& [device, segment] : xml.sensors) CHECK(ours->SegmentOf(device) == segment);
  CHECK(ours->SegmentOf("00B42268") == Segment::kChest);

  auto a = TakeFromMtManager(RealFiles(), *ours, MtImportOptions());
  auto b = TakeFromMtManager(RealFiles(), xml, MtImportOptions());
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  REQUIRE(a->frames.size() == b->frames.size());
  for (std::size_t i = 0; i < a->frames.size(); i += 97)
    CHECK(a->frames[i].pose == b->frames[i].pose);
}

TEST_CASE("missing packets are counted, bridged and keep time", "[mtmanager][real]") {
  std::vector<MtFile> files = RealFiles();
  auto whole = TakeFromMtManager(files, RealMap(), MtImportOptions());
  REQUIRE(whole.ok());
  // Drop the pelvis's packets 600..619, while the person stands (lines of the file: 6 header
  // lines, then from 472).
  MtFile& pelvis = files[5];
  REQUIRE(pelvis.name.ends_with("00B42279.txt"));
  std::vector<std::string> lines;
  std::istringstream in(pelvis.text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  const std::size_t first_row = 6 + (600 - 472);
  REQUIRE(lines[first_row].starts_with("00600\t"));
  lines.erase(lines.begin() + static_cast<long>(first_row),
              lines.begin() + static_cast<long>(first_row + 20));
  pelvis.text.clear();
  for (const std::string& line : lines) pelvis.text += line + "\n";

  MtImportReport report;
  auto gappy = TakeFromMtManager(files, RealMap(), MtImportOptions(), &report);
  REQUIRE(gappy.ok());
  CHECK(report.sensors[0].segment == Segment::kPelvis);
  CHECK(report.sensors[0].missing == 20);
  REQUIRE(gappy->frames.size() == whole->frames.size());
  // The frames across the gap keep their time and, slerped over 0.2 s of standing, lie within
  // a degree of what the sensor said.
  for (std::size_t i = 600 - 472; i < 620 - 472; ++i) {
    CHECK(gappy->frames[i].time_s == whole->frames[i].time_s);
    CHECK(GeodesicAngleDeg(ToGlobal(gappy->frames[i].pose)[0], ToGlobal(whole->frames[i].pose)[0]) <
          1.0);
  }
}

TEST_CASE("the packet counter wraps past 65535", "[mtmanager]") {
  auto e = ParseMtManagerExport(MatrixExport(Counters(65530, 65541)), ExportName("00B42279"));
  REQUIRE(e.ok());
  REQUIRE(e->counter.size() == 12);
  CHECK(e->counter.front() == 65530);
  CHECK(e->counter.back() == 65541);
  CHECK(e->missing == 0);
  CHECK(e->rate_hz == 100);
  CHECK(e->orientation_kind == "matrix");
}

TEST_CASE("quaternion, matrix and Euler columns give the same orientation", "[mtmanager]") {
  auto m = ParseMtManagerExport(MatrixExport({{1, kTurnZ90}}), ExportName("00B42279"));
  REQUIRE(m.ok());
  // 90 degrees about Z is (cos 45, 0, 0, sin 45).
  CHECK(GeodesicAngleDeg(m->orientation[0], RotZDeg(90)) < 1e-6);

  const Quat q = glm::normalize(Quat(0.9, 0.1, -0.3, 0.2));
  const EulerDeg e = EulerFromQuat(q);
  std::ostringstream quat, euler;
  quat.precision(9);
  euler.precision(9);
  quat << "// Update Rate: 60Hz\nPacketCounter\tQuat_q0\tQuat_q1\tQuat_q2\tQuat_q3\n7\t" << q.w
       << "\t" << q.x << "\t" << q.y << "\t" << q.z << "\n";
  euler << "// Update Rate: 60Hz\nPacketCounter\tRoll\tPitch\tYaw\n7\t" << e.roll << "\t" << e.pitch
        << "\t" << e.yaw << "\n";
  auto from_quat = ParseMtManagerExport(quat.str(), "x_00B42279.txt");
  auto from_euler = ParseMtManagerExport(euler.str(), "x_00B42279.txt");
  REQUIRE(from_quat.ok());
  REQUIRE(from_euler.ok());
  CHECK(from_quat->orientation_kind == "quaternion");
  CHECK(from_euler->orientation_kind == "euler");
  CHECK(GeodesicAngleDeg(from_quat->orientation[0], q) < 1e-6);
  CHECK(GeodesicAngleDeg(from_euler->orientation[0], q) < 1e-6);
  CHECK(from_quat->rate_hz == 60);
}

TEST_CASE("a bad export is refused, naming the file, the line and the column", "[mtmanager]") {
  const std::string name = ExportName("00B42279");
  auto rows = Counters(10, 12);
  std::string text = MatrixExport(rows);

  std::string not_number = text;
  not_number.replace(not_number.find("\t1\t0\t0\t0\t1"), 3, "\tx\t");
  CHECK(ExportError(not_number).message() ==
        name + ":5, column 4 (Mat[1][1]): 'x' is not a number");

  auto skewed = rows;
  skewed[1].second = {1, 0.2, 0, 0, 1, 0, 0, 0, 1};
  CHECK_THAT(ExportError(MatrixExport(skewed)).message(),
             Catch::StartsWith(name + ":6, column 4 (Mat[1][1]): the matrix is not a rotation"));

  auto twice = rows;
  twice[2].first = 11;
  CHECK(ExportError(MatrixExport(twice)).message() ==
        name + ":7, column 1 (PacketCounter): packet 11 comes twice in a row");
  auto back = rows;
  back[2].first = 9;
  CHECK(ExportError(MatrixExport(back)).message() ==
        name + ":7, column 1 (PacketCounter): packet 9 comes after packet 11");

  CHECK(ExportError(MatrixExport(rows, "fast")).message() ==
        name + ":2: update rate 'fast' is not a rate in (0, 1000] Hz");
  CHECK(ExportError("PacketCounter\tMat[1][1]\n").message() ==
        name + ":1: the header has no '// Update Rate: ...Hz' line; export with the header");
  CHECK(ExportError("// Update Rate: 100Hz\nPacketCounter\tAcc_X\n1\t0.5\n").message() ==
        name +
            ":2: no orientation columns; expected Quat_q0..Quat_q3, the nine Mat[i][j], or Roll, "
            "Pitch and Yaw");
  CHECK(ExportError("// Update Rate: 100Hz\nSampleTimeFine\tQuat_q0\tQuat_q1\tQuat_q2\tQuat_q3\n")
            .message() == name +
                              ":2: no PacketCounter column; export with it, so that dropped "
                              "packets can be told and time kept right");
  CHECK(
      ExportError(
          "// Update Rate: 100Hz\nPacketCounter\tQuat_q0\tQuat_q1\tQuat_q2\tQuat_q3\n1\t1\t0\t0\n")
          .message() == name + ":3: 4 columns, the header has 5");
  CHECK(ExportError("// Update Rate: "
                    "100Hz\nPacketCounter\tQuat_q0\tQuat_q1\tQuat_q2\tQuat_q3\n70000\t1\t0\t0\t0\n")
            .message() ==
        name +
            ":3, column 1 (PacketCounter): '70000' is not a packet counter (an integer 0..65535)");
  CHECK(ExportError("// Update Rate: "
                    "100Hz\nPacketCounter\tQuat_q0\tQuat_q1\tQuat_q2\tQuat_q3\n1\t2\t0\t0\t0\n")
            .message() ==
        name + ":3, column 2 (Quat_q0): quaternion norm 2 is not unit (allowed 1 +/- 0.001)");
  CHECK(ExportError("// Update Rate: 100Hz\nPacketCounter\tRoll\tPitch\tYaw\n1\t0\t95\t0\n")
            .message() == name + ":3, column 3 (Pitch): 95 degrees is outside -90..90");
  CHECK(ExportError(text, "walk.txt").message() ==
        "walk.txt: no device id in the file name (MT Manager names its exports ..._00B421E6.txt, "
        "the id last)");
  CHECK(ExportError(std::string("// Update Rate: 100Hz\n") + std::string(kMaxMtLineBytes + 1, 'a'))
            .message() == name + ":2: the line is 65537 bytes long; the limit is 65536");
}

TEST_CASE("a bad map is refused, naming the file and line", "[mtmanager]") {
  CHECK(ParseMtSensorMap("00B42279 pelvis\n00B42268 elbow_l\n", "map.txt").status().message() ==
        "map.txt:2: 'elbow_l' is not a segment (expected one of pelvis, chest, upper_arm_l, "
        "forearm_l, "
        "upper_arm_r, forearm_r, thigh_l, shank_l, thigh_r, shank_r)");
  CHECK(ParseMtSensorMap("B42279 pelvis\n", "map.txt").status().message() ==
        "map.txt:1: 'B42279' is not a device id (eight hexadecimal digits, as 00B42279)");
  CHECK(ParseMtSensorMap("00B42279\n", "map.txt").status().message() ==
        "map.txt:1: '00B42279' wants a device id and a segment");
  CHECK(ParseMtSensorMap("00B42279 pelvis\n00B42268 pelvis\n", "map.txt").status().message() ==
        "map.txt: devices 00B42279 and 00B42268 are both on pelvis");
  CHECK(ParseMtSensorMap("# nothing\n", "map.txt").status().message() ==
        "map.txt: the map puts no sensor on any of our segments");
  CHECK(ParseMtSensorMap("<OpenSimDocument>\n<ExperimentalSensor name=\"_123\">\n"
                         "<name_in_model>pelvis_imu</name_in_model></ExperimentalSensor>",
                         "m.xml")
            .status()
            .message() ==
        "m.xml:2: '123' is not a device id (eight hexadecimal digits, as _00B42279)");
  CHECK(ParseMtSensorMap("<OpenSimDocument>\n<!-- <ExperimentalSensor name=\"_00000000\"> -->\n"
                         "<ExperimentalSensor name=\"_00B42279\">\n</ExperimentalSensor>",
                         "m.xml")
            .status()
            .message() == "m.xml:3: ExperimentalSensor has no name_in_model");
}

TEST_CASE("sensors that do not fit together are refused", "[mtmanager]") {
  auto map = ParseMtSensorMap("00B42279 pelvis\n00B42268 chest\n", "map.txt");
  REQUIRE(map.ok());
  const auto file = [](const char* device, const std::string& text) {
    return MtFile{ExportName(device), text};
  };
  const std::string pelvis = MatrixExport(Counters(10, 20));

  std::vector<MtFile> rates = {file("00B42279", pelvis),
                               file("00B42268", MatrixExport(Counters(10, 20), "60Hz"))};
  CHECK(TakeFromMtManager(rates, *map, MtImportOptions()).status().message() ==
        ExportName("00B42268") + ": update rate 60 Hz, but " + ExportName("00B42279") +
            " has 100 Hz");

  std::vector<MtFile> apart = {file("00B42279", pelvis),
                               file("00B42268", MatrixExport(Counters(30, 40)))};
  CHECK(TakeFromMtManager(apart, *map, MtImportOptions()).status().message() ==
        "the sensors' packet counters do not overlap: one starts at 30, after another ends at 20");

  auto gap = Counters(10, 20);
  auto after = Counters(300, 310);
  gap.insert(gap.end(), after.begin(), after.end());
  std::vector<MtFile> long_gap = {file("00B42279", MatrixExport(gap)),
                                  file("00B42268", MatrixExport(Counters(10, 310)))};
  CHECK(TakeFromMtManager(long_gap, *map, MtImportOptions()).status().message() ==
        ExportName("00B42279") +
            ": packets 20 to 300 are 279 missing in a row; the import bridges at most 200");

  std::vector<MtFile> no_pelvis = {file("00B42268", pelvis)};
  CHECK(TakeFromMtManager(no_pelvis, *map, MtImportOptions()).status().message() ==
        "worn segments 'chest' leave out the pelvis, which every other segment is measured from");

  std::vector<MtFile> twice = {file("00B42279", pelvis), MtFile{"copy_00B42279.txt", pelvis}};
  CHECK(TakeFromMtManager(twice, *map, MtImportOptions()).status().message() ==
        "copy_00B42279.txt: device 00B42279 comes twice (also " + ExportName("00B42279") + ")");

  // Without a standing reset the sensors' own frames are the segments': the chest turned 90
  // degrees from the pelvis reads so.
  auto chest = Counters(10, 20);
  for (auto& row : chest) row.second = kTurnZ90;
  std::vector<MtFile> turned = {file("00B42279", pelvis), file("00B42268", MatrixExport(chest))};
  MtImportOptions raw;
  raw.standing.reset();
  auto take = TakeFromMtManager(turned, *map, raw);
  REQUIRE(take.ok());
  CHECK(take->frames.size() == 11);
  CHECK(GeodesicAngleDeg(take->frames[3].pose[Index(Segment::kChest)], RotZDeg(90)) < 1e-6);
  CHECK(take->info.worn == *ParseSegmentSet("pelvis,chest"));
  // With it, the chest reads upright where the person stood.
  auto reset = TakeFromMtManager(turned, *map, MtImportOptions());
  REQUIRE(reset.ok());
  CHECK(GeodesicAngleDeg(reset->frames[3].pose[Index(Segment::kChest)], Identity()) < 1e-6);
}

}  // namespace
}  // namespace emotion

namespace emotion {
namespace {

TEST_CASE("two sensors' exports on either side of the counter's wrap line up", "[mtmanager]") {
  auto map = ParseMtSensorMap("00B42279 pelvis\n00B42268 chest\n", "map.txt");
  REQUIRE(map.ok());
  // The pelvis's export starts at 65530; the chest's first row came after the wrap, at 2.
  std::vector<MtFile> files = {
      MtFile{ExportName("00B42279"), MatrixExport(Counters(65530, 65545))},
      MtFile{ExportName("00B42268"), MatrixExport(Counters(65538, 65550))}};
  MtImportReport report;
  auto take = TakeFromMtManager(files, *map, MtImportOptions(), &report);
  INFO(take.status().message());
  REQUIRE(take.ok());
  // Frames for packets 65538..65545 (2..9 after the wrap): the ones both have.
  CHECK(take->frames.size() == 8);
  CHECK(report.sensors[1].first_counter == 65538);
}

TEST_CASE("an OpenSim map whose sensor tag runs into its closing tag is refused", "[mtmanager]") {
  CHECK(ParseMtSensorMap(
            "<OpenSimDocument>\n<ExperimentalSensor name=\"_00B42279\"</ExperimentalSensor>\n"
            "<ExperimentalSensor name=\"_00B42268\"><name_in_model>torso_imu</name_in_model>"
            "</ExperimentalSensor>",
            "m.xml")
            .status()
            .message() == "m.xml:2: ExperimentalSensor is not closed");
  // A tag name followed by a line break is a tag all the same.
  auto map = ParseMtSensorMap(
      "<OpenSimDocument>\n<ExperimentalSensor\n name=\"_00B42279\">"
      "<name_in_model>pelvis_imu</name_in_model></ExperimentalSensor>",
      "m.xml");
  REQUIRE(map.ok());
  CHECK(map->SegmentOf("00B42279") == Segment::kPelvis);
}

}  // namespace
}  // namespace emotion
