#include "emotion/take_opensense.h"

#include <algorithm>
#include <bit>
#include <catch2/catch.hpp>
#include <charconv>
#include <filesystem>
#include <random>

#include "real_motion.h"
#include "shell.h"

namespace emotion {
namespace {

const char kAllWornHeader[] =
    "DataRate=100.000000\n"
    "DataType=Quaternion\n"
    "version=3\n"
    "OpenSimVersion=4.5\n"
    "endheader\n"
    "time\tpelvis_imu\ttorso_imu\thumerus_l_imu\tradius_l_imu\thumerus_r_imu\tradius_r_imu\t"
    "femur_l_imu\ttibia_l_imu\tfemur_r_imu\ttibia_r_imu\n";

bool SameBits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// A take of random relative orientations at `rate_hz`, the segments not in `worn` the identity.
Take RandomTake(std::size_t frames, double rate_hz, SegmentSet worn, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Take take;
  take.info.rate_hz = rate_hz;
  take.info.worn = worn;
  for (std::size_t i = 0; i < frames; ++i) {
    Frame f;
    f.time_s = static_cast<double>(i) / rate_hz;
    for (Quat& q : f.pose)
      q = glm::normalize(Quat(normal(rng), normal(rng), normal(rng), normal(rng)));
    KeepWorn(worn, f.pose);
    take.frames.push_back(f);
  }
  return take;
}

// Every frame at the same time, every segment within 1e-9 rad, unworn ones exactly the identity.
void CheckSameMotion(const Take& a, const Take& b) {
  REQUIRE(a.frames.size() == b.frames.size());
  CHECK(b.info.worn == a.info.worn);
  std::size_t off = 0;
  double worst_rad = 0;
  for (std::size_t i = 0; i < a.frames.size(); ++i) {
    if (!SameBits(a.frames[i].time_s, b.frames[i].time_s)) ++off;
    for (Segment s : kAllSegments) {
      const Quat& q = b.frames[i].pose[Index(s)];
      if (!a.info.worn.Has(s) && !(q.w == 1 && q.x == 0 && q.y == 0 && q.z == 0)) ++off;
      worst_rad = std::max(worst_rad, GeodesicAngleRad(a.frames[i].pose[Index(s)], q));
    }
  }
  CHECK(off == 0);
  CHECK(worst_rad < 1e-9);
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::size_t from = 0;
  for (std::size_t at; (at = text.find('\n', from)) != std::string::npos; from = at + 1) {
    lines.push_back(text.substr(from, at - from));
  }
  return lines;
}

// A file of the two given data lines (or more) under a header of pelvis_imu and femur_l_imu.
const char kSmallHeader[] =
    "DataRate=100.000000\nDataType=Quaternion\nversion=3\nOpenSimVersion=4.5\nendheader\n"
    "time\tpelvis_imu\tfemur_l_imu\n";

std::string ErrorOf(const std::string& text) {
  auto take = TakeFromOpenSense(text, "walk.sto", TakeInfo{});
  if (take.ok()) return "(accepted)";
  CHECK(take.status().code() == ErrorCode::kInvalidArgument);
  return take.status().message();
}

TEST_CASE("OpenSense: the header is what OpenSim's orientations files have", "[opensense]") {
  CHECK(OpenSenseHeader(100) == kAllWornHeader);
  SegmentSet legs;
  for (Segment s : {Segment::kPelvis, Segment::kThighL, Segment::kShankL}) legs.Add(s);
  CHECK(OpenSenseHeader(60, legs) ==
        "DataRate=60.000000\nDataType=Quaternion\nversion=3\nOpenSimVersion=4.5\nendheader\n"
        "time\tpelvis_imu\tfemur_l_imu\ttibia_l_imu\n");
  // A rate six decimals do not hold is written in full, so that it reads back the same.
  CHECK(OpenSenseHeader(100.0 / 3, legs).starts_with("DataRate=33.333333333333336\n"));
  CHECK(OpenSenseHeader(59.94, legs).starts_with("DataRate=59.940000\n"));
}

TEST_CASE("OpenSense: the IMU names, and those of OpenSim's own Xsens mapping file",
          "[opensense]") {
  for (Segment s : kAllSegments) CHECK(SegmentFromOpenSenseImuName(OpenSenseImuName(s)) == s);
  CHECK(SegmentFromOpenSenseImuName("ulna_l_imu") == Segment::kForearmL);
  CHECK(SegmentFromOpenSenseImuName("ulna_r_imu") == Segment::kForearmR);
  CHECK_FALSE(SegmentFromOpenSenseImuName("calcn_r_imu").has_value());
  CHECK_FALSE(SegmentFromOpenSenseImuName("pelvis").has_value());

  // OpenSense's example: the names_in_model of its eight Xsens sensors. The feet have no segment
  // of ours; every other name is one of ours.
  const std::string path = std::string(EMOTION_OPENSENSE_DIR) + "/myIMUMappings.xml";
  REQUIRE(std::filesystem::exists(path));
  const std::string xml = testing::ReadFileText(path);
  std::vector<std::string> names;
  const std::string open = "<name_in_model>", close = "</name_in_model>";
  for (std::size_t at = xml.find(open); at != std::string::npos; at = xml.find(open, at + 1)) {
    const std::size_t from = at + open.size();
    names.push_back(xml.substr(from, xml.find(close, from) - from));
  }
  REQUIRE(names.size() == 8);
  std::size_t ours = 0;
  for (const std::string& name : names) {
    const auto segment = SegmentFromOpenSenseImuName(name);
    CHECK(segment.has_value() == !name.starts_with("calcn_"));
    if (segment) {
      CHECK(OpenSenseImuName(*segment) == name);
      ++ours;
    }
  }
  CHECK(ours == 6);
}

TEST_CASE("OpenSense: a take with every segment worn comes back the same", "[opensense]") {
  Take take = RandomTake(240, 120, SegmentSet::All(), 26);
  take.frames[10].milestone = 1;
  const std::string sto = TakeToOpenSense(take);
  const std::vector<std::string> lines = Lines(sto);
  REQUIRE(lines.size() == 6 + take.frames.size());
  CHECK(sto.starts_with("DataRate=120.000000\nDataType=Quaternion\n"));

  // Each cell is the segment's global orientation, w,x,y,z.
  const Pose global = ToGlobal(take.frames[3].pose);
  const std::string& line = lines[6 + 3];
  std::vector<std::string> cells;
  for (std::size_t from = 0, at = 0; at != std::string::npos; from = at + 1) {
    at = line.find('\t', from);
    cells.push_back(line.substr(from, at == std::string::npos ? at : at - from));
  }
  REQUIRE(cells.size() == 1 + kSegmentCount);
  const Quat& forearm = global[Index(Segment::kForearmL)];
  std::string expected;
  for (double v : {forearm.w, forearm.x, forearm.y, forearm.z}) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    expected += (expected.empty() ? "" : ",") + std::string(buf, r.ptr);
  }
  CHECK(cells[1 + Index(Segment::kForearmL)] == expected);

  TakeInfo info;
  info.routine = "sun-salutation";
  info.player = "someone";
  OpenSenseImportReport report;
  auto back = TakeFromOpenSense(sto, "walk.sto", info, &report);
  REQUIRE(back.ok());
  CheckSameMotion(take, *back);
  CHECK(back->info.rate_hz == 120);
  CHECK(back->info.routine == "sun-salutation");
  CHECK(back->info.player == "someone");
  CHECK(back->frames[10].milestone == 0);  // milestones are not in the format
  CHECK(report.rate_from_header);
  CHECK(report.imus.size() == kSegmentCount);
  CHECK(report.ignored.empty());
}

TEST_CASE("OpenSense: only the worn segments get a column, and come back worn", "[opensense]") {
  // The left forearm worn without its upper arm: its global orientation is the chest's turned by
  // its relative one, and it comes back the same.
  SegmentSet worn;
  for (Segment s : {Segment::kPelvis, Segment::kChest, Segment::kForearmL, Segment::kUpperArmR,
                    Segment::kForearmR, Segment::kThighL, Segment::kShankL}) {
    worn.Add(s);
  }
  const Take take = RandomTake(100, 100, worn, 7);
  const std::string sto = TakeToOpenSense(take);
  const std::vector<std::string> lines = Lines(sto);
  REQUIRE(lines.size() > 6);
  CHECK(lines[5] ==
        "time\tpelvis_imu\ttorso_imu\tradius_l_imu\thumerus_r_imu\tradius_r_imu\tfemur_l_"
        "imu\ttibia_l_imu");
  CHECK(std::count(lines[6].begin(), lines[6].end(), '\t') == 7);
  OpenSenseImportReport report;
  auto back = TakeFromOpenSense(sto, "walk.sto", TakeInfo{}, &report);
  REQUIRE(back.ok());
  CheckSameMotion(take, *back);
  CHECK(report.imus == std::vector<std::string>{"pelvis_imu", "torso_imu", "radius_l_imu",
                                                "humerus_r_imu", "radius_r_imu", "femur_l_imu",
                                                "tibia_l_imu"});
}

TEST_CASE("OpenSense: a researcher's file in, with ulna names, other sensors and no DataRate",
          "[opensense]") {
  const Quat tilt = RotXDeg(90);  // the pelvis
  const Quat knee = RotYDeg(30);  // the thigh in the world
  const std::string sto =
      "\xEF\xBB\xBFwalking_orientations\r\n"
      "DataType=Quaternion\r\n"
      "version=3\r\n"
      "OpenSimVersion=4.1\r\n"
      "nRows=3\r\n"
      "endheader\r\n"
      "time\tpelvis_imu\tcalcn_r_imu\tfemur_r_imu\tulna_l_imu\r\n"
      "0.5\t0.7071067811865476,0.7071067811865476,0,0\tgarbage\t0.9659258262890683,0,0."
      "25881904510252074,0\t"
      "+1,0,0,0\r\n"
      "0.52\t0.7071067811865476,0.7071067811865476,0,0\t\t 0.9659258262890683, 0, "
      "0.25881904510252074, 0 \t"
      "1.0004,0,0,0\r\n"
      "0.54\t0.7071067811865476,0.7071067811865476,0,0\t1,0,0,0\t0.9659258262890683,0,0."
      "25881904510252074,0\t"
      "1,0,0,0\r\n"
      "\r\n";
  TakeInfo info;
  info.rate_hz = 25;
  OpenSenseImportReport report;
  auto take = TakeFromOpenSense(sto, "walk.sto", info, &report);
  REQUIRE(take.ok());
  REQUIRE(take->frames.size() == 3);
  CHECK(take->frames[0].time_s == 0.5);
  CHECK(take->frames[2].time_s == 0.54);
  CHECK(take->info.rate_hz == Approx(50).epsilon(1e-9));  // the time column's
  CHECK_FALSE(report.rate_from_header);
  CHECK(report.imus == std::vector<std::string>{"pelvis_imu", "femur_r_imu", "ulna_l_imu"});
  CHECK(report.ignored == std::vector<std::string>{"calcn_r_imu"});
  SegmentSet worn;
  for (Segment s : {Segment::kPelvis, Segment::kThighR, Segment::kForearmL}) worn.Add(s);
  CHECK(take->info.worn == worn);
  for (const Frame& f : take->frames) {
    CHECK(GeodesicAngleDeg(f.pose[Index(Segment::kPelvis)], tilt) < 1e-9);
    CHECK(GeodesicAngleDeg(f.pose[Index(Segment::kThighR)], Inverse(tilt) * knee) < 1e-9);
    // The forearm is upright in the world; its unworn upper arm and chest follow the pelvis.
    CHECK(GeodesicAngleDeg(f.pose[Index(Segment::kForearmL)], Inverse(tilt)) < 1e-9);
    CHECK(f.pose[Index(Segment::kChest)] == Identity());
    CHECK(f.pose[Index(Segment::kUpperArmL)] == Identity());
  }
  // Within 1e-3 of unit: renormalised.
  CHECK(glm::length(take->frames[1].pose[Index(Segment::kForearmL)]) == Approx(1).epsilon(1e-15));
}

TEST_CASE("OpenSense: a header without DataRate and one frame keeps the caller's rate",
          "[opensense]") {
  TakeInfo info;
  info.rate_hz = 25;
  auto take = TakeFromOpenSense("DataType=Quaternion\nendheader\ntime\tpelvis_imu\n0\t1,0,0,0\n",
                                "one.sto", info);
  REQUIRE(take.ok());
  CHECK(take->info.rate_hz == 25);
  CHECK(take->info.worn.Count() == 1);
  auto empty =
      TakeFromOpenSense("DataType=Quaternion\nendheader\ntime\tpelvis_imu\n", "none.sto", info);
  REQUIRE(empty.ok());
  CHECK(empty->frames.empty());
}

TEST_CASE("OpenSense: every error names the file and line, and the column where there is one",
          "[opensense]") {
  const std::string head = kSmallHeader;
  const std::string row = "0\t1,0,0,0\t1,0,0,0\n";
  // The header and the labels line.
  CHECK(ErrorOf("") == "walk.sto:1: the file ends before its endheader line");
  CHECK(ErrorOf("DataType=Quaternion\nversion=3\n") ==
        "walk.sto:2: the file ends before its endheader line");
  CHECK(ErrorOf("DataType=Vec3\nendheader\n") ==
        "walk.sto:1: DataType 'Vec3': an orientations file has DataType=Quaternion");
  CHECK(ErrorOf("DataRate=100\nversion=3\nendheader\ntime\tpelvis_imu\n") ==
        "walk.sto:3: the header has no DataType=Quaternion line: not an orientations file");
  CHECK(ErrorOf("DataRate=abc\nDataType=Quaternion\nendheader\n") ==
        "walk.sto:1: DataRate 'abc' is not a rate in (0, 1000] Hz");
  CHECK_THAT(ErrorOf("DataType=Quaternion\nDataRate=0\nendheader\n"),
             Catch::StartsWith("walk.sto:2: DataRate '0'"));
  CHECK_THAT(ErrorOf("DataType=Quaternion\nDataRate=5000\nendheader\n"),
             Catch::StartsWith("walk.sto:2: DataRate '5000'"));
  std::string many;
  for (int i = 0; i < 100; ++i) many += "comment=" + std::to_string(i) + "\n";
  CHECK(ErrorOf(many + "endheader\n") == "walk.sto:101: no endheader line in the first 100 lines");
  CHECK(
      ErrorOf("DataType=Quaternion\nendheader\n") ==
      "walk.sto:3: the file ends after endheader; expected the labels line (time, then the IMUs)");
  CHECK(ErrorOf("DataType=Quaternion\nendheader\nt\tpelvis_imu\n") ==
        "walk.sto:3, column 1: 't': the labels line starts with time");
  CHECK(ErrorOf("DataType=Quaternion\nendheader\ntime\tfemur_l_imu\n") ==
        "walk.sto:3: no pelvis_imu column: the pelvis is always worn, every other segment is "
        "measured from it");
  CHECK(ErrorOf("DataType=Quaternion\nendheader\ntime\tpelvis_imu\tradius_l_imu\tulna_l_imu\n") ==
        "walk.sto:3, column 4 (ulna_l_imu): a second column for forearm_l; the first is column 3 "
        "(radius_l_imu)");
  CHECK(ErrorOf("DataType=Quaternion\nendheader\ntime\tpelvis_imu\t\n") ==
        "walk.sto:3, column 3: no name");
  CHECK(ErrorOf("DataType=Quaternion\nendheader\ntime\tpelvis_imu\t" + std::string(129, 'a') +
                "\n") == "walk.sto:3, column 3: a name of 129 bytes; at most 128");
  std::string wide = "DataType=Quaternion\nendheader\ntime\tpelvis_imu";
  for (int i = 0; i < 255; ++i) wide += "\textra_" + std::to_string(i);
  CHECK(ErrorOf(wide + "\n") == "walk.sto:3: more than 256 columns");
  CHECK(ErrorOf("DataType=Quaternion\n" + std::string(70000, ' ') + "\nendheader\n") ==
        "walk.sto:2: the line is longer than 65536 bytes");

  // The data lines.
  CHECK(ErrorOf(head + row + "0.01\t1,0,0,0\n") == "walk.sto:8: 2 columns; the labels line has 3");
  CHECK(ErrorOf(head + row + "0.01\t1,0,0,0\t1,0,0,0\t1,0,0,0\n") ==
        "walk.sto:8: more than 3 columns; the labels line has 3");
  CHECK(ErrorOf(head + row + "0.01\t1,0,0,0\tabc,0,0,0\n") ==
        "walk.sto:8, column 3 (femur_l_imu): 'abc' is not a number");
  CHECK(ErrorOf(head + row + "0.01\t1,0,0,0\t1,0,0\n") ==
        "walk.sto:8, column 3 (femur_l_imu): '1,0,0' is not a quaternion w,x,y,z (3 numbers)");
  CHECK(ErrorOf(head + row + "0.01\t1,0,0,0\t1,0,0,0,0\n") ==
        "walk.sto:8, column 3 (femur_l_imu): '1,0,0,0,0' is not a quaternion w,x,y,z (more than 4 "
        "numbers)");
  CHECK(ErrorOf(head + row + "0.01\t0.9,0,0,0\t1,0,0,0\n") ==
        "walk.sto:8, column 2 (pelvis_imu): '0.9,0,0,0': quaternion norm 0.9 is not unit (allowed "
        "1 +/- 0.001)");
  CHECK(ErrorOf(head + row + "0.01\t1,0,0,0\tnan,0,0,0\n") ==
        "walk.sto:8, column 3 (femur_l_imu): 'nan,0,0,0': quaternion has a NaN or infinite "
        "component");
  CHECK(ErrorOf(head + row + "0.01\t0,0,0,0\t1,0,0,0\n") ==
        "walk.sto:8, column 2 (pelvis_imu): '0,0,0,0': quaternion is zero");
  CHECK(ErrorOf(head + "0.5\t1,0,0,0\t1,0,0,0\n0.25\t1,0,0,0\t1,0,0,0\n") ==
        "walk.sto:8, column 1 (time): '0.25' is before the previous line's 0.5");
  CHECK(ErrorOf(head + "-0.5\t1,0,0,0\t1,0,0,0\n") ==
        "walk.sto:7, column 1 (time): '-0.5' is not in 0..1000000 s");
  CHECK(ErrorOf(head + "2e6\t1,0,0,0\t1,0,0,0\n") ==
        "walk.sto:7, column 1 (time): '2e6' is not in 0..1000000 s");
  CHECK(ErrorOf(head + "inf\t1,0,0,0\t1,0,0,0\n") ==
        "walk.sto:7, column 1 (time): 'inf' is not a finite number");
  CHECK(ErrorOf(head + "\x01\t1,0,0,0\t1,0,0,0\n") ==
        "walk.sto:7, column 1 (time): '?' is not a finite number");
  CHECK(ErrorOf(head + row + "\n" + row) ==
        "walk.sto:8: the line is empty; blank lines are allowed only at the end");
  CHECK(ErrorOf(head + "0\t1,0,0,0\t1," + std::string(130, '0') + ",0,0\n") ==
        "walk.sto:7, column 3 (femur_l_imu): a cell of 136 bytes; at most 128");
  CHECK(ErrorOf(head + "0\t1,0,0,0\t" + std::string(70000, '1') + "\n") ==
        "walk.sto:7: the line is longer than 65536 bytes");
  CHECK(
      ErrorOf("DataType=Quaternion\nendheader\ntime\tpelvis_imu\n0\t1,0,0,0\n0.0001\t1,0,0,0\n") ==
      "walk.sto: the median time step of 0.0001 s gives a rate above the limit of 1000 Hz");

  // The caller's metadata is checked first.
  TakeInfo bad;
  bad.rate_hz = -1;
  CHECK_FALSE(TakeFromOpenSense(head + row, "walk.sto", bad).ok());
}

TEST_CASE("OpenSense: the CMU sun salutation goes out to OpenSim and comes back the same",
          "[opensense]") {
  const auto& imported = testing::CmuSunSalutation();
  REQUIRE(imported.take.ok());
  const Take& take = *imported.take;
  REQUIRE(take.frames.size() > 1000);
  const std::string sto = TakeToOpenSense(take);
  CHECK(sto.starts_with(kAllWornHeader));
  TakeInfo info = take.info;
  info.rate_hz = 1;
  auto back = TakeFromOpenSense(sto, "144_30.sto", info);
  REQUIRE(back.ok());
  CHECK(back->info.rate_hz == 100);
  CheckSameMotion(take, *back);
}

}  // namespace
}  // namespace emotion
