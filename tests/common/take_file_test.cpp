#include "emotion/take_file.h"

#include <bit>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>

#include "temp_dir.h"

namespace emotion {
namespace {

// A take with random unit quaternions, random time steps and sparse milestones.
Take RandomTake(std::mt19937_64& rng, std::size_t frames, double start_s = 0) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> step(0.001, 0.02);
  Take take;
  take.info = {"sun-salutation", 100.0, "player \xC3\xA9", "2026-12-13T10:00:00Z", "sim", {}, {}};
  double t = start_s;
  for (std::size_t i = 0; i < frames; ++i) {
    Frame f;
    f.time_s = t;
    t += step(rng);
    f.milestone = i % 37 == 5 ? static_cast<std::uint32_t>(i / 37 + 1) : 0;
    for (Quat& q : f.pose)
      q = glm::normalize(Quat(normal(rng), normal(rng), normal(rng), normal(rng)));
    take.frames.push_back(f);
  }
  return take;
}

// The first difference between two frame sequences, bit for bit; empty when they are the same.
std::string FirstDifference(const std::vector<Frame>& a, const std::vector<Frame>& b) {
  if (a.size() != b.size())
    return "sizes " + std::to_string(a.size()) + " and " + std::to_string(b.size());
  const auto bits = [](double v) { return std::bit_cast<std::uint64_t>(v); };
  for (std::size_t i = 0; i < a.size(); ++i) {
    bool same = bits(a[i].time_s) == bits(b[i].time_s) && a[i].milestone == b[i].milestone;
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      const Quat& p = a[i].pose[s];
      const Quat& q = b[i].pose[s];
      same = same && bits(p.w) == bits(q.w) && bits(p.x) == bits(q.x) && bits(p.y) == bits(q.y) &&
             bits(p.z) == bits(q.z);
    }
    if (!same) return "frame " + std::to_string(i);
  }
  return "";
}

std::vector<Frame> Slice(const Take& take, std::size_t from, std::size_t to) {
  return {take.frames.begin() + static_cast<std::ptrdiff_t>(from),
          take.frames.begin() + static_cast<std::ptrdiff_t>(to)};
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// What a live session records of its gate: milestone 2 skipped, milestone 3 passed after the
// tolerance was widened, every wait a different number that no decimal writes exactly.
std::vector<GateRecord> LiveGateRecords() {
  return {{1, 1.0 + 1.0 / 3, 1.0, 15.0, false},
          {2, 40.0, 1.0, 25.0, true},
          {3, 9.01 + 1e-12, 1.5, 20.0, false}};
}

// A header written field by field as docs/take-format.md lays it out, independent of the
// encoder: the version, the four strings and, from version 2, the skipped milestones, from
// version 3 the gate records.
std::string HandMadeHeader(std::uint16_t version, const TakeInfo& info) {
  std::string out("EMOTAKE\n", 8);
  const auto uint = [&](std::uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) out += static_cast<char>((v >> (8 * i)) & 0xFF);
  };
  const auto f64 = [&](double v) { uint(std::bit_cast<std::uint64_t>(v), 8); };
  uint(version, 2);
  uint(kSegmentCount, 2);
  f64(info.rate_hz);
  for (const std::string* text : {&info.routine, &info.player, &info.recorded_at, &info.source}) {
    uint(text->size(), 2);
    out += *text;
  }
  if (version >= 2) {
    uint(info.skipped_milestones.size(), 2);
    for (std::uint32_t m : info.skipped_milestones) uint(m, 2);
  }
  if (version >= 3) {
    uint(info.gate.size(), 2);
    for (const GateRecord& r : info.gate) {
      uint(r.milestone, 2);
      f64(r.waited_s);
      f64(r.required_hold_s);
      f64(r.tolerance_deg);
      uint(r.skipped ? 1 : 0, 1);
    }
  }
  uint(Crc32(out), 4);
  return out;
}

// Header, then blocks of 4, 5 and 3 frames, assembled from the public pieces of the format.
struct ThreeBlocks {
  Take take;
  std::string bytes;
  std::size_t block1_at = 0, block2_at = 0;  // byte offsets of the second and third block
};
ThreeBlocks MakeThreeBlocks() {
  std::mt19937_64 rng(7);
  ThreeBlocks f;
  f.take = RandomTake(rng, 12);
  Take header_only;
  header_only.info = f.take.info;
  f.bytes = EncodeTake(header_only);
  f.bytes += EncodeFrameBlock(Slice(f.take, 0, 4));
  f.block1_at = f.bytes.size();
  f.bytes += EncodeFrameBlock(Slice(f.take, 4, 9));
  f.block2_at = f.bytes.size();
  f.bytes += EncodeFrameBlock(Slice(f.take, 9, 12));
  return f;
}

TEST_CASE("CRC-32 gives the IEEE check value", "[take_file]") {
  CHECK(Crc32("123456789") == 0xCBF43926u);
  CHECK(Crc32("") == 0u);
  CHECK(Crc32("a") == 0xE8B7BE43u);
  CHECK(Crc32("The quick brown fox jumps over the lazy dog") == 0x414FA339u);
}

TEST_CASE("CRC-32 eight bytes a step agrees with the bit-by-bit definition", "[take_file]") {
  // Every length 0-40 at every start 0-7, so the eight-byte loop and the byte tail both run,
  // from aligned and unaligned addresses.
  std::string bytes;
  std::uint32_t x = 12345;
  for (int i = 0; i < 48; ++i) {
    x = x * 1103515245u + 12345u;
    bytes.push_back(static_cast<char>(x >> 24));
  }
  const auto bitwise = [](std::string_view b) {
    std::uint32_t c = 0xFFFFFFFFu;
    for (char ch : b) {
      c ^= static_cast<unsigned char>(ch);
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    }
    return c ^ 0xFFFFFFFFu;
  };
  for (std::size_t start = 0; start < 8; ++start) {
    for (std::size_t n = 0; n <= 40; ++n) {
      const std::string_view part = std::string_view(bytes).substr(start, n);
      INFO("start " << start << ", length " << n);
      CHECK(Crc32(part) == bitwise(part));
    }
  }
}

TEST_CASE("a random take round-trips bit for bit in memory and on disk", "[take_file]") {
  std::mt19937_64 rng(42);
  const Take take = RandomTake(rng, 250);

  TakeReadReport report;
  auto decoded = DecodeTake(EncodeTake(take), &report);
  REQUIRE(decoded.ok());
  CHECK(report.blocks == 3);
  CHECK_FALSE(report.truncated());
  CHECK(FirstDifference(decoded->frames, take.frames) == "");
  CHECK(decoded->info.routine == take.info.routine);
  CHECK(decoded->info.player == take.info.player);
  CHECK(decoded->info.recorded_at == take.info.recorded_at);
  CHECK(decoded->info.source == take.info.source);
  CHECK(decoded->info.rate_hz == take.info.rate_hz);

  testing::TempDir dir;
  const std::string path = dir.file("random.take");
  REQUIRE(WriteTakeFile(path, take).ok());
  CHECK_FALSE(std::filesystem::exists(path + ".tmp"));
  auto read = ReadTakeFile(path);
  REQUIRE(read.ok());
  CHECK(FirstDifference(read->frames, take.frames) == "");
}

TEST_CASE("an empty take and strings at the length limit round-trip", "[take_file]") {
  Take take;
  take.info.routine = std::string(kMaxInfoStringBytes, 'r');
  take.info.source = "";
  take.info.rate_hz = 60;
  auto decoded = DecodeTake(EncodeTake(take));
  REQUIRE(decoded.ok());
  CHECK(decoded->frames.empty());
  CHECK(decoded->info.routine == take.info.routine);
  CHECK(decoded->info.rate_hz == 60);
}

TEST_CASE("a file cut off at any byte of its last block opens with the complete blocks",
          "[take_file]") {
  const ThreeBlocks f = MakeThreeBlocks();
  const std::size_t last_block = f.bytes.size() - f.block2_at;
  for (std::size_t cut = 1; cut < last_block; ++cut) {
    INFO("cut after " << cut << " bytes of the last block");
    TakeReadReport report;
    auto take = DecodeTake(std::string_view(f.bytes).substr(0, f.block2_at + cut), &report);
    REQUIRE(take.ok());
    CHECK(report.blocks == 2);
    CHECK(report.truncated_bytes == cut);
    CHECK(FirstDifference(take->frames, Slice(f.take, 0, 9)) == "");
  }
  TakeReadReport report;
  auto whole = DecodeTake(f.bytes, &report);
  REQUIRE(whole.ok());
  CHECK(report.blocks == 3);
  CHECK_FALSE(report.truncated());

  // The same through the file system, cut inside the block header and inside the checksum.
  testing::TempDir dir;
  for (std::size_t cut : {std::size_t{6}, last_block - 2}) {
    const std::string path = dir.file("cut.take");
    WriteBytes(path, f.bytes.substr(0, f.block2_at + cut));
    auto take = ReadTakeFile(path, &report);
    REQUIRE(take.ok());
    CHECK(take->frames.size() == 9);
    CHECK(report.truncated_bytes == cut);
  }
}

TEST_CASE("a damaged byte in a complete block is refused, naming the block", "[take_file]") {
  const ThreeBlocks f = MakeThreeBlocks();
  const struct {
    std::size_t index, from, to;
  } blocks[] = {{1, f.block1_at, f.block2_at}, {2, f.block2_at, f.bytes.size()}};
  for (const auto& block : blocks) {
    const std::string where =
        "block " + std::to_string(block.index) + " at byte " + std::to_string(block.from);
    for (std::size_t at = block.from; at < block.to; ++at) {
      for (unsigned char flip : {0x01, 0x80}) {
        std::string bytes = f.bytes;
        bytes[at] = static_cast<char>(bytes[at] ^ flip);
        INFO("byte " << at << " xor " << int(flip));
        auto take = DecodeTake(bytes);
        REQUIRE_FALSE(take.ok());
        CHECK(take.status().code() == ErrorCode::kCorrupt);
        CHECK_THAT(take.status().message(), Catch::StartsWith(where));
      }
    }
  }
}

TEST_CASE("a damaged header is refused", "[take_file]") {
  const ThreeBlocks f = MakeThreeBlocks();
  const std::size_t header = EncodeTake(Take{f.take.info, {}}).size();
  for (std::size_t at = 0; at < header; ++at) {
    if (at == 8 || at == 9) continue;  // the version: a higher one is kUnsupported (tested below)
    std::string bytes = f.bytes;
    bytes[at] = static_cast<char>(bytes[at] ^ 0x01);
    INFO("byte " << at);
    auto take = DecodeTake(bytes);
    REQUIRE_FALSE(take.ok());
    CHECK(take.status().code() == ErrorCode::kCorrupt);
  }
}

TEST_CASE("a header cut short is refused with the offset", "[take_file]") {
  const std::string bytes = EncodeTake(Take{});
  for (std::size_t cut = 1; cut < bytes.size(); ++cut) {
    INFO("cut at " << cut);
    auto take = DecodeTake(std::string_view(bytes).substr(0, cut));
    REQUIRE_FALSE(take.ok());
    CHECK(take.status().code() == ErrorCode::kCorrupt);
    CHECK(take.status().message() ==
          "the file ends at byte " + std::to_string(cut) + ", inside the header: it is cut short");
  }
  CHECK(DecodeTake("").status().code() == ErrorCode::kCorrupt);
}

TEST_CASE("a wrong magic is refused as not a take file", "[take_file]") {
  std::string bytes = EncodeTake(Take{});
  bytes[3] = 'X';
  auto take = DecodeTake(bytes);
  REQUIRE_FALSE(take.ok());
  CHECK(take.status().code() == ErrorCode::kCorrupt);
  CHECK(take.status().message() == "not a take file: bad magic at byte 0");
  CHECK(DecodeTake("time_s,milestone,pelvis_qw\n").status().message() ==
        "not a take file: bad magic at byte 0");
}

TEST_CASE("a newer format version is refused as unsupported", "[take_file]") {
  std::string bytes = EncodeTake(Take{});
  bytes[8] =
      static_cast<char>(kTakeFileVersion + 1);  // the version, little-endian u16 after the magic
  auto take = DecodeTake(bytes);
  REQUIRE_FALSE(take.ok());
  CHECK(take.status().code() == ErrorCode::kUnsupported);
  CHECK(take.status().message() == "take file version 5 is newer than this program's 4");
}

TEST_CASE("an over-long header string is refused before it is read", "[take_file]") {
  std::string bytes = EncodeTake(Take{});
  // The routine's u16 length follows magic (8), version (2), segment count (2) and rate (8).
  bytes[20] = static_cast<char>(300 & 0xFF);
  bytes[21] = static_cast<char>(300 >> 8);
  auto take = DecodeTake(bytes);
  REQUIRE_FALSE(take.ok());
  CHECK(take.status().code() == ErrorCode::kCorrupt);
  CHECK(take.status().message() ==
        "header field routine at byte 20 is 300 bytes long; the limit is 256");

  TakeInfo info;
  info.player = std::string(kMaxInfoStringBytes + 1, 'p');
  testing::TempDir dir;
  CHECK(TakeWriter::Create(dir.file("long.take"), info).status().code() ==
        ErrorCode::kInvalidArgument);
}

TEST_CASE("frames with bad values are refused even under a good checksum", "[take_file]") {
  Frame bad;
  bad.pose[Index(Segment::kChest)] = Quat(0.5, 0.5, 0.5, 0.4);
  auto block = DecodeFrameBlock(EncodeFrameBlock(std::vector<Frame>{Frame{}, bad}));
  REQUIRE_FALSE(block.ok());
  CHECK(block.status().code() == ErrorCode::kCorrupt);
  CHECK_THAT(block.status().message(),
             Catch::StartsWith("frame 1: segment chest: quaternion norm"));

  // Times go back between blocks 0 and 1.
  std::mt19937_64 rng(3);
  const Take early = RandomTake(rng, 5, 1.0);
  const Take late = RandomTake(rng, 5, 0.5);
  std::string bytes = EncodeTake(Take{early.info, {}});
  const std::size_t block1_at = bytes.size() + EncodeFrameBlock(early.frames).size();
  bytes += EncodeFrameBlock(early.frames) + EncodeFrameBlock(late.frames);
  auto take = DecodeTake(bytes);
  REQUIRE_FALSE(take.ok());
  CHECK(take.status().code() == ErrorCode::kCorrupt);
  CHECK_THAT(take.status().message(),
             Catch::StartsWith("block 1 at byte " + std::to_string(block1_at) + ": frame 0: time"));
}

TEST_CASE("a lone block must be exactly one whole block", "[take_file]") {
  std::mt19937_64 rng(5);
  const Take take = RandomTake(rng, 3);
  const std::string block = EncodeFrameBlock(take.frames);
  auto whole = DecodeFrameBlock(block);
  REQUIRE(whole.ok());
  CHECK(FirstDifference(*whole, take.frames) == "");
  CHECK(DecodeFrameBlock(block.substr(0, block.size() - 1)).status().code() == ErrorCode::kCorrupt);
  CHECK(DecodeFrameBlock(block + "x").status().code() == ErrorCode::kCorrupt);
  CHECK(DecodeFrameBlock(block, take.frames[1].time_s).status().code() == ErrorCode::kCorrupt);
  CHECK(DecodeFrameBlock(EncodeFrameBlock({})).ok());
}

TEST_CASE("TakeWriter appends in blocks, OpenForAppend cuts a torn block and continues",
          "[take_file]") {
  std::mt19937_64 rng(11);
  const Take take = RandomTake(rng, 50);
  testing::TempDir dir;
  const std::string path = dir.file("spool.take");
  {
    auto writer = TakeWriter::Create(path, take.info, 10);
    REQUIRE(writer.ok());
    for (std::size_t i = 0; i < 35; ++i) REQUIRE((*writer)->Append(take.frames[i]).ok());
    // Three blocks of ten are on disk before any explicit flush.
    CHECK(ReadTakeFile(path)->frames.size() == 30);
    REQUIRE((*writer)->Flush(true).ok());
    CHECK((*writer)->frames_written() == 35);
    REQUIRE((*writer)->Close().ok());
    CHECK((*writer)->Append(take.frames[35]).code() == ErrorCode::kFailedPrecondition);
  }
  // A crash while the fourth block (5 frames) was being written: 7 of its bytes never landed.
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size - 7);
  const std::size_t torn = EncodeFrameBlock(Slice(take, 30, 35)).size() - 7;

  TakeReadReport report;
  auto writer = TakeWriter::OpenForAppend(path, &report);
  REQUIRE(writer.ok());
  CHECK(report.blocks == 3);
  CHECK(report.truncated_bytes == torn);
  CHECK((*writer)->frames_written() == 30);
  CHECK((*writer)->last_time_s() == take.frames[29].time_s);
  Frame early = take.frames[29];
  early.time_s = take.frames[28].time_s;
  CHECK((*writer)->Append(early).code() == ErrorCode::kInvalidArgument);
  for (std::size_t i = 30; i < 50; ++i) REQUIRE((*writer)->Append(take.frames[i]).ok());
  REQUIRE((*writer)->Close().ok());

  auto read = ReadTakeFile(path, &report);
  REQUIRE(read.ok());
  CHECK_FALSE(report.truncated());
  CHECK(FirstDifference(read->frames, take.frames) == "");
}

TEST_CASE("OS errors name the path", "[take_file]") {
  testing::TempDir dir;
  const std::string missing = dir.file("missing.take");
  auto read = ReadTakeFile(missing);
  CHECK(read.status().code() == ErrorCode::kNotFound);
  CHECK_THAT(read.status().message(), Catch::Contains(missing) && Catch::Contains("No such file"));
  const std::string nowhere = dir.file("no/such/dir/x.take");
  auto writer = TakeWriter::Create(nowhere, TakeInfo{});
  CHECK(writer.status().code() == ErrorCode::kIo);
  CHECK_THAT(writer.status().message(), Catch::Contains(nowhere));
  CHECK(WriteTakeFile(nowhere, Take{}).code() == ErrorCode::kIo);
}

TEST_CASE("WriteTakeFile refuses invalid frames and keeps the old file", "[take_file]") {
  testing::TempDir dir;
  const std::string path = dir.file("keep.take");
  std::mt19937_64 rng(13);
  const Take good = RandomTake(rng, 3);
  REQUIRE(WriteTakeFile(path, good).ok());
  Take bad = good;
  bad.frames[2].pose[Index(Segment::kShankR)] = Quat(0, 0, 0, 0);
  const Status s = WriteTakeFile(path, bad);
  CHECK(s.code() == ErrorCode::kInvalidArgument);
  CHECK_THAT(s.message(), Catch::StartsWith("frame 2: segment shank_r: "));
  CHECK(FirstDifference(ReadTakeFile(path)->frames, good.frames) == "");
}

}  // namespace

TEST_CASE("Skipped milestones travel in a version 2 header, without any the file is version 1",
          "[take_file]") {
  std::mt19937_64 rng(5);
  Take take = RandomTake(rng, 40);
  const std::string plain = EncodeTake(take);
  CHECK(plain[8] == 1);
  take.info.skipped_milestones = {1, 2};
  const std::string with = EncodeTake(take);
  CHECK(with[8] == 2);
  auto back = DecodeTake(with);
  REQUIRE(back.ok());
  CHECK(back->info.skipped_milestones == std::vector<std::uint32_t>{1, 2});
  CHECK(back->frames.size() == take.frames.size());
  auto old = DecodeTake(plain);
  REQUIRE(old.ok());
  CHECK(old->info.skipped_milestones.empty());
  // Out of order, or beyond the limit: refused when written and when read.
  take.info.skipped_milestones = {3, 2};
  CHECK(ValidateInfo(take.info).message() ==
        "skipped milestone 2 does not follow 3: skipped milestones increase, 1..1000");
  // A count beyond the limit is refused before anything is read for it.
  std::string bad = with;
  std::size_t count_at = 20;
  for (const std::string* f :
       {&take.info.routine, &take.info.player, &take.info.recorded_at, &take.info.source}) {
    count_at += 2 + f->size();
  }
  REQUIRE(static_cast<unsigned char>(bad[count_at]) == 2);
  bad[count_at] = static_cast<char>(0xD0);  // 2000, little-endian
  bad[count_at + 1] = 0x07;
  auto refused = DecodeTake(bad);
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.status().message() == "header at byte " + std::to_string(count_at) +
                                          " lists 2000 skipped milestones; the limit is 1000");
}

TEST_CASE("Gate records travel in a version 3 header, bit for bit, in memory and on disk",
          "[take_file]") {
  std::mt19937_64 rng(17);
  Take take = RandomTake(rng, 120);
  for (const GateRecord& r : LiveGateRecords()) AddGateRecord(take.info, r);
  CHECK(take.info.skipped_milestones == std::vector<std::uint32_t>{2});
  REQUIRE(ValidateInfo(take.info).ok());
  const std::string bytes = EncodeTake(take);
  CHECK(bytes[8] == 3);
  CHECK(bytes.substr(0, HandMadeHeader(3, take.info).size()) == HandMadeHeader(3, take.info));
  auto back = DecodeTake(bytes);
  REQUIRE(back.ok());
  CHECK(back->info.gate == LiveGateRecords());
  CHECK(back->info.skipped_milestones == std::vector<std::uint32_t>{2});
  CHECK(FirstDifference(back->frames, take.frames) == "");

  testing::TempDir dir;
  REQUIRE(WriteTakeFile(dir.file("live.take"), take).ok());
  auto read = ReadTakeFile(dir.file("live.take"));
  REQUIRE(read.ok());
  CHECK(read->info.gate == LiveGateRecords());
  // A recording that carries them keeps them when it is opened again to append.
  {
    auto writer = TakeWriter::Create(dir.file("spool.take"), take.info);
    REQUIRE(writer.ok());
    REQUIRE((*writer)->Append(take.frames[0]).ok());
    REQUIRE((*writer)->Close().ok());
  }
  auto reopened = TakeWriter::OpenForAppend(dir.file("spool.take"));
  REQUIRE(reopened.ok());
  REQUIRE((*reopened)->Append(take.frames[1]).ok());
  REQUIRE((*reopened)->Close().ok());
  auto spool = ReadTakeFile(dir.file("spool.take"));
  REQUIRE(spool.ok());
  CHECK(spool->info.gate == LiveGateRecords());
  CHECK(spool->frames.size() == 2);
}

TEST_CASE(
    "A take without gate records is written as version 1 or 2, and versions 1 and 2 still read",
    "[take_file]") {
  std::mt19937_64 rng(19);
  Take take = RandomTake(rng, 30);
  const std::string blocks = EncodeTake(take).substr(EncodeTake(Take{take.info, {}}).size());
  // The lowest version that holds what the take has, so that earlier readers read it.
  CHECK(EncodeTake(take).substr(0, HandMadeHeader(1, take.info).size()) ==
        HandMadeHeader(1, take.info));
  take.info.skipped_milestones = {2, 5};
  CHECK(EncodeTake(take).substr(0, HandMadeHeader(2, take.info).size()) ==
        HandMadeHeader(2, take.info));
  // Files of the earlier versions, made field by field, read with no gate records.
  for (const std::uint16_t version : {1, 2}) {
    CAPTURE(version);
    TakeInfo info = take.info;
    if (version == 1) info.skipped_milestones.clear();
    auto old = DecodeTake(HandMadeHeader(version, info) + blocks);
    REQUIRE(old.ok());
    CHECK(old->info.skipped_milestones == info.skipped_milestones);
    CHECK(old->info.gate.empty());
    CHECK(old->info.source == "sim");
    CHECK(FirstDifference(old->frames, take.frames) == "");
  }
  // Version 3 with no records at all is a valid file too.
  auto empty = DecodeTake(HandMadeHeader(3, take.info) + blocks);
  REQUIRE(empty.ok());
  CHECK(empty->info.gate.empty());
  CHECK(empty->info.skipped_milestones == std::vector<std::uint32_t>{2, 5});
}

TEST_CASE("Gate records out of bounds are refused when written and read, naming what was wrong",
          "[take_file]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    std::function<void(TakeInfo&)> spoil;
    std::string message;
  };
  const std::vector<Case> cases = {
      {[](TakeInfo& i) { i.gate[0].waited_s = -0.5; },
       "gate record 1 (milestone 1): waited_s -0.5 is not in 0..3600 s"},
      {[&](TakeInfo& i) { i.gate[2].waited_s = nan; },
       "gate record 3 (milestone 3): waited_s nan is not in 0..3600 s"},
      {[](TakeInfo& i) { i.gate[2].waited_s = 3600.5; },
       "gate record 3 (milestone 3): waited_s 3600.5 is not in 0..3600 s"},
      {[&](TakeInfo& i) { i.gate[1].required_hold_s = inf; },
       "gate record 2 (milestone 2): required_hold_s inf is not in 0..3600 s"},
      {[](TakeInfo& i) { i.gate[0].tolerance_deg = 0; },
       "gate record 1 (milestone 1): tolerance_deg 0 is not in (0, 180] degrees"},
      {[](TakeInfo& i) { i.gate[1].tolerance_deg = 181; },
       "gate record 2 (milestone 2): tolerance_deg 181 is not in (0, 180] degrees"},
      {[](TakeInfo& i) { i.gate[2].milestone = 2; },
       "gate record 3 (milestone 2): the milestone does not follow 2: gate records go in "
       "increasing "
       "milestones, 1..1000"},
      {[](TakeInfo& i) { i.gate[0].milestone = 0; },
       "gate record 1 (milestone 0): the milestone does not follow 0: gate records go in "
       "increasing "
       "milestones, 1..1000"},
      {[](TakeInfo& i) { i.gate[2].milestone = 1001; },
       "gate record 3 (milestone 1001): the milestone is above 1000: gate records go in increasing "
       "milestones, 1..1000"},
      {[](TakeInfo& i) { i.gate[0].skipped = true; },
       "gate record 1 (milestone 1): says skipped, but the skipped milestones do not list it"},
      {[](TakeInfo& i) { i.skipped_milestones.clear(); },
       "gate record 2 (milestone 2): says skipped, but the skipped milestones do not list it"},
      {[](TakeInfo& i) { i.gate[1].skipped = false; },
       "gate record 2 (milestone 2): is not skipped, but the skipped milestones list it"},
      {[](TakeInfo& i) {
         i.skipped_milestones = {2, 4};
       },
       "skipped milestone 4 has no gate record, though the take has gate records"},
      {[](TakeInfo& i) {
         i.skipped_milestones.clear();
         i.gate.clear();
         for (std::uint32_t k = 1; k <= 1001; ++k) i.gate.push_back({k, 1, 1, 15, false});
       },
       "1001 gate records; the limit is 1000"},
  };
  testing::TempDir dir;
  std::mt19937_64 rng(23);
  Take take = RandomTake(rng, 5);
  for (const GateRecord& r : LiveGateRecords()) AddGateRecord(take.info, r);
  for (const Case& c : cases) {
    CAPTURE(c.message);
    Take bad = take;
    c.spoil(bad.info);
    CHECK(ValidateInfo(bad.info).message() == c.message);
    const Status written = WriteTakeFile(dir.file("bad.take"), bad);
    CHECK(written.code() == ErrorCode::kInvalidArgument);
    CHECK(written.message() == c.message);
    // The same values from a file: damage, named the same way (too many records are refused
    // by their count, before any is read).
    auto read = DecodeTake(EncodeTake(bad));
    REQUIRE_FALSE(read.ok());
    CHECK(read.status().code() == ErrorCode::kCorrupt);
    if (bad.info.gate.size() > kMaxMilestones) {
      CHECK_THAT(read.status().message(),
                 Catch::EndsWith(" lists 1001 gate records; the limit is 1000"));
    } else {
      CHECK(read.status().message() == "header: " + c.message);
    }
  }
}

TEST_CASE("A damaged version 3 header is refused before its records are read", "[take_file]") {
  TakeInfo info;
  for (const GateRecord& r : LiveGateRecords()) AddGateRecord(info, r);
  const std::string good = HandMadeHeader(3, info);
  REQUIRE(DecodeTake(good).ok());
  // The count and the records start after the skipped milestone list.
  std::size_t count_at = 20;
  for (const std::string* f : {&info.routine, &info.player, &info.recorded_at, &info.source})
    count_at += 2 + f->size();
  count_at += 2 + 2 * info.skipped_milestones.size();
  REQUIRE(static_cast<unsigned char>(good[count_at]) == 3);

  std::string many = good;
  many[count_at] = static_cast<char>(0xE9);  // 1001, little-endian
  many[count_at + 1] = 0x03;
  CHECK(DecodeTake(many).status().message() == "header at byte " + std::to_string(count_at) +
                                                   " lists 1001 gate records; the limit is 1000");

  // The skipped byte of the second record, re-checksummed so that only its value is wrong.
  std::string flag = good.substr(0, good.size() - 4);
  const std::size_t flag_at = count_at + 2 + 27 + 26;
  REQUIRE(flag[flag_at] == 1);
  flag[flag_at] = 2;
  const std::uint32_t crc = Crc32(flag);
  for (int i = 0; i < 4; ++i) flag += static_cast<char>((crc >> (8 * i)) & 0xFF);
  auto bad_flag = DecodeTake(flag);
  CHECK(bad_flag.status().code() == ErrorCode::kCorrupt);
  CHECK(bad_flag.status().message() == "header at byte " + std::to_string(flag_at) +
                                           ": gate record 2 has skipped = 2; it is 0 or 1");

  for (std::size_t cut = count_at; cut < good.size(); ++cut) {
    CAPTURE(cut);
    CHECK(DecodeTake(good.substr(0, cut)).status().message() ==
          "the file ends at byte " + std::to_string(cut) + ", inside the header: it is cut short");
  }
  // Any other flipped bit of the records is caught by the header's checksum.
  for (std::size_t at = count_at; at < good.size(); ++at) {
    std::string flipped = good;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x10);
    CAPTURE(at);
    CHECK(DecodeTake(flipped).status().code() == ErrorCode::kCorrupt);
  }
}

}  // namespace emotion
