#include "emotion/take_csv.h"

#include <bit>
#include <catch2/catch.hpp>
#include <random>

namespace emotion {
namespace {

const char kExpectedHeader[] =
    "time_s,milestone,"
    "pelvis_qw,pelvis_qx,pelvis_qy,pelvis_qz,chest_qw,chest_qx,chest_qy,chest_qz,"
    "upper_arm_l_qw,upper_arm_l_qx,upper_arm_l_qy,upper_arm_l_qz,"
    "forearm_l_qw,forearm_l_qx,forearm_l_qy,forearm_l_qz,"
    "upper_arm_r_qw,upper_arm_r_qx,upper_arm_r_qy,upper_arm_r_qz,"
    "forearm_r_qw,forearm_r_qx,forearm_r_qy,forearm_r_qz,"
    "thigh_l_qw,thigh_l_qx,thigh_l_qy,thigh_l_qz,shank_l_qw,shank_l_qx,shank_l_qy,shank_l_qz,"
    "thigh_r_qw,thigh_r_qx,thigh_r_qy,thigh_r_qz,shank_r_qw,shank_r_qx,shank_r_qy,shank_r_qz";

// The 42 fields of a line for a frame at `time` in the identity pose.
std::vector<std::string> IdentityRow(const std::string& time) {
  std::vector<std::string> row = {time, "0"};
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    for (const char* v : {"1", "0", "0", "0"}) row.push_back(v);
  }
  return row;
}

std::string Join(const std::vector<std::string>& row) {
  std::string line;
  for (const std::string& f : row) line += (line.empty() ? "" : ",") + f;
  return line;
}

// Header, then the given rows, each ending in "\n".
std::string Csv(const std::vector<std::vector<std::string>>& rows) {
  std::string text = std::string(kExpectedHeader) + "\n";
  for (const auto& row : rows) text += Join(row) + "\n";
  return text;
}

std::string ErrorOf(const std::string& text) {
  auto take = TakeFromCsv(text, TakeInfo{});
  if (take.ok()) return "(accepted)";
  CHECK(take.status().code() == ErrorCode::kInvalidArgument);
  return take.status().message();
}

bool SameBits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

TEST_CASE("the CSV header is exactly the specified columns", "[take_csv]") {
  CHECK(CsvHeader() == kExpectedHeader);
}

TEST_CASE("CSV round-trips a random take to the same doubles", "[take_csv]") {
  std::mt19937_64 rng(21);
  std::normal_distribution<double> normal;
  Take take;
  for (std::size_t i = 0; i < 200; ++i) {
    Frame f;
    f.time_s = static_cast<double>(i) / 120.0;
    f.milestone = i % 50 == 10 ? static_cast<std::uint32_t>(i / 50 + 1) : 0;
    for (Quat& q : f.pose)
      q = glm::normalize(Quat(normal(rng), normal(rng), normal(rng), normal(rng)));
    take.frames.push_back(f);
  }
  const std::string csv = TakeToCsv(take);
  CHECK(csv.starts_with(CsvHeader() + "\n"));
  TakeInfo info;
  info.routine = "sun-salutation";
  info.rate_hz = 100;
  auto back = TakeFromCsv(csv, info);
  REQUIRE(back.ok());
  CHECK(back->info.routine == "sun-salutation");
  CHECK(back->info.rate_hz == Approx(120.0).epsilon(1e-9));
  REQUIRE(back->frames.size() == take.frames.size());
  std::size_t differing = 0;
  for (std::size_t i = 0; i < take.frames.size(); ++i) {
    const Frame& a = take.frames[i];
    const Frame& b = back->frames[i];
    bool same = SameBits(a.time_s, b.time_s) && a.milestone == b.milestone;
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      for (int c = 0; c < 4; ++c) same = same && SameBits(a.pose[s][c], b.pose[s][c]);
    }
    differing += same ? 0 : 1;
  }
  CHECK(differing == 0);
}

TEST_CASE("CSV accepts CRLF, a missing final newline, trailing blank lines and a BOM",
          "[take_csv]") {
  const std::string lf = Csv({IdentityRow("0"), IdentityRow("0.5")});
  std::string crlf;
  for (char c : lf) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  for (const std::string& text :
       {lf, crlf, lf.substr(0, lf.size() - 1), crlf.substr(0, crlf.size() - 2), lf + "\n\n",
        "\xEF\xBB\xBF" + lf}) {
    auto take = TakeFromCsv(text, TakeInfo{});
    REQUIRE(take.ok());
    REQUIRE(take->frames.size() == 2);
    CHECK(take->frames[1].time_s == 0.5);
    CHECK(take->info.rate_hz == 2.0);
  }
}

TEST_CASE("CSV rate is the median of the positive time steps", "[take_csv]") {
  // Steps 0.01, 0 (a repeated time), 0.01, 0.04: the positive ones' median is 0.01.
  const std::string odd = Csv({IdentityRow("0"), IdentityRow("0.01"), IdentityRow("0.01"),
                               IdentityRow("0.02"), IdentityRow("0.06")});
  CHECK(TakeFromCsv(odd, TakeInfo{})->info.rate_hz == Approx(100));
  // Steps 0.01 and 0.03: the median of an even count is the mean of the middle two.
  const std::string even = Csv({IdentityRow("0"), IdentityRow("0.01"), IdentityRow("0.04")});
  CHECK(TakeFromCsv(even, TakeInfo{})->info.rate_hz == Approx(50));
  // One frame: the given rate stays.
  TakeInfo info;
  info.rate_hz = 60;
  CHECK(TakeFromCsv(Csv({IdentityRow("0")}), info)->info.rate_hz == 60);
  CHECK(ErrorOf(Csv({IdentityRow("0"), IdentityRow("0.0001")})) ==
        "the median time step of 0.0001 s gives a rate above the limit of 1000 Hz");
}

TEST_CASE("CSV renormalises quaternions within 1e-3 of unit and refuses the rest", "[take_csv]") {
  auto row = IdentityRow("0");
  row[6] = "0.6";     // chest_qw
  row[7] = "0.8009";  // chest_qx: norm 1.00072
  auto take = TakeFromCsv(Csv({row}), TakeInfo{});
  REQUIRE(take.ok());
  const Quat q = take->frames[0].pose[Index(Segment::kChest)];
  CHECK(glm::length(q) == Approx(1.0).margin(1e-15));
  CHECK(q.x / q.w == Approx(0.8009 / 0.6).epsilon(1e-14));

  row[7] = "0.8012";  // norm 1.00096: still within
  CHECK(TakeFromCsv(Csv({row}), TakeInfo{}).ok());
  row[7] = "0.8020";  // norm 1.0016
  CHECK(ErrorOf(Csv({row})) ==
        "line 2, column 7 (chest_qw): '0.6,0.8020,0,0': quaternion norm 1.0016 is not unit "
        "(allowed 1 +/- 0.001)");
}

TEST_CASE("CSV errors name the line, the column and the offending text", "[take_csv]") {
  const auto with = [](std::size_t column, const std::string& value) {
    auto row = IdentityRow("0.02");
    row[column] = value;
    return Csv({IdentityRow("0"), IdentityRow("0.01"), row});
  };
  CHECK(ErrorOf(with(6, "abc")) == "line 4, column 7 (chest_qw): 'abc' is not a number");
  CHECK(ErrorOf(with(6, "")) == "line 4, column 7 (chest_qw): '' is not a number");
  CHECK(ErrorOf(with(6, "1.0x")) == "line 4, column 7 (chest_qw): '1.0x' is not a number");
  CHECK(ErrorOf(with(2, "nan")) == "line 4, column 3 (pelvis_qw): 'nan' is not a finite number");
  CHECK(ErrorOf(with(41, "-inf")) ==
        "line 4, column 42 (shank_r_qz): '-inf' is not a finite number");
  CHECK(ErrorOf(with(10, "0")) ==
        "line 4, column 11 (upper_arm_l_qw): '0,0,0,0': quaternion is zero");
  CHECK(ErrorOf(with(0, "-0.5")) == "line 4, column 1 (time_s): '-0.5' is negative");
  CHECK(ErrorOf(with(0, "0.005")) ==
        "line 4, column 1 (time_s): '0.005' is before the previous line's 0.01");
  CHECK(ErrorOf(with(1, "1.5")) ==
        "line 4, column 2 (milestone): '1.5' is not a non-negative integer");
  CHECK(ErrorOf(with(1, "-1")) ==
        "line 4, column 2 (milestone): '-1' is not a non-negative integer");
  CHECK(ErrorOf(with(1, "5000")) ==
        "line 4, column 2 (milestone): '5000' is above the limit of 1000");
  CHECK(ErrorOf(with(5, std::string(100, '9') + "z")) ==
        "line 4, column 6 (pelvis_qz): '" + std::string(40, '9') + "...' is not a number");
}

TEST_CASE("CSV refuses wrong column counts, blank lines and a different header", "[take_csv]") {
  auto short_row = IdentityRow("0.01");
  short_row.pop_back();
  CHECK(ErrorOf(Csv({IdentityRow("0"), short_row})) == "line 3: 41 columns, expected 42");
  auto long_row = IdentityRow("0.01");
  long_row.push_back("0");
  CHECK(ErrorOf(Csv({long_row})) == "line 2: 43 columns, expected 42");
  CHECK(ErrorOf(std::string(kExpectedHeader) + "\n" + Join(IdentityRow("0")) + "\n\n" +
                Join(IdentityRow("1")) + "\n") ==
        "line 3 is empty; blank lines are allowed only at the end");

  std::string renamed = Csv({IdentityRow("0")});
  renamed.replace(renamed.find("pelvis_qy"), 9, "pelvis_y");
  CHECK(ErrorOf(renamed) == "line 1, column 5: header says 'pelvis_y', expected 'pelvis_qy'");
  const std::string header(kExpectedHeader);
  CHECK(ErrorOf(header.substr(0, header.rfind(',')) + "\n") ==
        "line 1: the header has 41 columns, expected 42 (time_s, milestone, then 4 per segment)");
  CHECK(ErrorOf("") == "line 1: the text is empty; expected the header");

  TakeInfo bad_info;
  bad_info.rate_hz = 0;
  CHECK(TakeFromCsv(Csv({IdentityRow("0")}), bad_info).status().code() ==
        ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace emotion
