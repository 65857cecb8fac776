// The binary take file. The byte layout is specified in docs/take-format.md; every field is
// written and read byte by byte, little-endian, so the file does not depend on the host.
#include "emotion/take_file.h"

#include <unistd.h>

#include <array>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>

namespace emotion {
namespace {

constexpr std::string_view kFileMagic("EMOTAKE\n", 8);
constexpr std::string_view kBlockMagic("EMBK", 4);
constexpr std::size_t kQuatBytes = 4 * 8;
constexpr std::size_t kFrameBytes = 8 + 4 + kSegmentCount * kQuatBytes;  // 332
static_assert(kFrameBytes == kTakeFrameBytes);
constexpr std::size_t kBlockHeaderBytes = 4 + 4 + 4;
constexpr std::size_t kCrcBytes = 4;
// A gate record in a version 3 header: milestone u16, waited_s, required_hold_s and tolerance_deg
// f64, skipped u8.
constexpr std::size_t kGateRecordBytes = 2 + 3 * 8 + 1;

// CRC-32 tables for eight bytes a step ("slicing by 8"): table[0] is the classic byte table, and
// table[k][n] is the CRC of byte n followed by k zero bytes, so eight lookups that do not depend
// on each other replace eight that do. A block of frames is checked on every write and read.
using CrcTables = std::array<std::array<std::uint32_t, 256>, 8>;
constexpr CrcTables MakeCrcTables() {
  CrcTables t{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[0][n] = c;
  }
  for (std::size_t k = 1; k < 8; ++k) {
    for (std::size_t n = 0; n < 256; ++n) t[k][n] = (t[k - 1][n] >> 8) ^ t[0][t[k - 1][n] & 0xFF];
  }
  return t;
}
constexpr CrcTables kCrc = MakeCrcTables();

// Appends little-endian fields to a byte string.
class ByteWriter {
 public:
  explicit ByteWriter(std::string& out) : out_(out) {}
  void U8(std::uint8_t v) { Uint(v, 1); }
  void U16(std::uint16_t v) { Uint(v, 2); }
  void U32(std::uint32_t v) { Uint(v, 4); }
  void F64(double v) { Uint(std::bit_cast<std::uint64_t>(v), 8); }
  void Bytes(std::string_view b) { out_.append(b); }

 private:
  void Uint(std::uint64_t v, int bytes) {
    char b[8];
    for (int i = 0; i < bytes; ++i) b[i] = static_cast<char>((v >> (8 * i)) & 0xFF);
    out_.append(b, static_cast<std::size_t>(bytes));
  }
  std::string& out_;
};

// Reads little-endian fields at known-valid positions; callers check the length first.
std::uint64_t Uint(std::string_view b, std::size_t at, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) {
    v |= static_cast<std::uint64_t>(static_cast<unsigned char>(b[at + i])) << (8 * i);
  }
  return v;
}
std::uint16_t U16(std::string_view b, std::size_t at) {
  return static_cast<std::uint16_t>(Uint(b, at, 2));
}
std::uint32_t U32(std::string_view b, std::size_t at) {
  return static_cast<std::uint32_t>(Uint(b, at, 4));
}
double F64(std::string_view b, std::size_t at) { return std::bit_cast<double>(Uint(b, at, 8)); }

std::string Hex32(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08x", v);
  return buf;
}

// "<path>: <what>: <strerror(errno)>"; call it right after the failing call, before errno changes.
std::string OsError(const std::string& path, std::string_view what) {
  const int err = errno;
  return path + ": " + std::string(what) + ": " + std::strerror(err);
}

void EncodeHeader(const TakeInfo& info, std::string& out) {
  const std::size_t start = out.size();
  ByteWriter w(out);
  w.Bytes(kFileMagic);
  // The lowest version that holds what the take has, so that older readers read it.
  const bool worn = !info.worn.IsAll();
  const bool gates = worn || !info.gate.empty();
  const bool skips = gates || !info.skipped_milestones.empty();
  w.U16(worn ? 4 : gates ? 3 : skips ? 2 : 1);
  w.U16(static_cast<std::uint16_t>(kSegmentCount));
  w.F64(info.rate_hz);
  for (const std::string* s : {&info.routine, &info.player, &info.recorded_at, &info.source}) {
    // Longer strings fail ValidateInfo when read; cut here so the length field cannot wrap.
    const std::string_view v = std::string_view(*s).substr(0, 0xFFFF);
    w.U16(static_cast<std::uint16_t>(v.size()));
    w.Bytes(v);
  }
  if (skips) {
    // More fail ValidateInfo when read; cut here so the count cannot wrap.
    const std::size_t n = std::min<std::size_t>(info.skipped_milestones.size(), kMaxMilestones + 1);
    w.U16(static_cast<std::uint16_t>(n));
    for (std::size_t i = 0; i < n; ++i) {
      w.U16(
          static_cast<std::uint16_t>(std::min<std::uint32_t>(info.skipped_milestones[i], 0xFFFF)));
    }
  }
  if (gates) {
    const std::size_t n = std::min<std::size_t>(info.gate.size(), kMaxMilestones + 1);
    w.U16(static_cast<std::uint16_t>(n));
    for (std::size_t i = 0; i < n; ++i) {
      const GateRecord& r = info.gate[i];
      w.U16(static_cast<std::uint16_t>(std::min<std::uint32_t>(r.milestone, 0xFFFF)));
      w.F64(r.waited_s);
      w.F64(r.required_hold_s);
      w.F64(r.tolerance_deg);
      w.U8(r.skipped ? 1 : 0);
    }
  }
  if (worn) w.U16(info.worn.bits());
  w.U32(Crc32(std::string_view(out).substr(start)));
}

Status HeaderCutShort(std::size_t size) {
  return Status::Corrupt("the file ends at byte " + std::to_string(size) +
                         ", inside the header: it is cut short");
}

// The u16 count of a list in the header at *at, whose entries are `entry_bytes` long: checked
// against kMaxMilestones before anything is read for them, and the entries checked to be all
// there. *at moves past the count.
Result<std::size_t> HeaderListCount(std::string_view b, std::size_t* at, std::size_t entry_bytes,
                                    const char* what) {
  if (b.size() < *at + 2) return HeaderCutShort(b.size());
  const std::size_t count = U16(b, *at);
  if (count > kMaxMilestones) {
    return Status::Corrupt("header at byte " + std::to_string(*at) + " lists " +
                           std::to_string(count) + " " + what + "; the limit is " +
                           std::to_string(kMaxMilestones));
  }
  *at += 2;
  if (b.size() < *at + entry_bytes * count) return HeaderCutShort(b.size());
  return count;
}

// Parses the header; *size receives its length in bytes.
Result<TakeInfo> DecodeHeader(std::string_view b, std::size_t* size) {
  if (b.empty()) return Status::Corrupt("the file is empty; a take file starts with a header");
  const std::size_t magic_seen = std::min(b.size(), kFileMagic.size());
  if (b.substr(0, magic_seen) != kFileMagic.substr(0, magic_seen)) {
    return Status::Corrupt("not a take file: bad magic at byte 0");
  }
  std::size_t at = kFileMagic.size();
  if (b.size() < at + 4) return HeaderCutShort(b.size());
  // The version comes first so that a newer layout is named as such rather than as damage.
  const std::uint16_t version = U16(b, at);
  if (version > kTakeFileVersion) {
    return Status::Unsupported("take file version " + std::to_string(version) +
                               " is newer than this program's " + std::to_string(kTakeFileVersion));
  }
  if (version == 0) return Status::Corrupt("take file version 0 at byte 8 is not valid");
  const std::uint16_t segments = U16(b, at + 2);
  if (segments != kSegmentCount) {
    return Status::Corrupt("header at byte 10 says " + std::to_string(segments) +
                           " segments per frame; expected " + std::to_string(kSegmentCount));
  }
  at += 4;
  if (b.size() < at + 8) return HeaderCutShort(b.size());
  TakeInfo info;
  info.rate_hz = F64(b, at);
  at += 8;
  const std::pair<const char*, std::string*> fields[] = {{"routine", &info.routine},
                                                         {"player", &info.player},
                                                         {"recorded_at", &info.recorded_at},
                                                         {"source", &info.source}};
  for (const auto& [name, value] : fields) {
    if (b.size() < at + 2) return HeaderCutShort(b.size());
    const std::size_t length = U16(b, at);
    if (length > kMaxInfoStringBytes) {
      return Status::Corrupt("header field " + std::string(name) + " at byte " +
                             std::to_string(at) + " is " + std::to_string(length) +
                             " bytes long; the limit is " + std::to_string(kMaxInfoStringBytes));
    }
    at += 2;
    if (b.size() < at + length) return HeaderCutShort(b.size());
    value->assign(b.substr(at, length));
    at += length;
  }
  if (version >= 2) {
    auto count = HeaderListCount(b, &at, 2, "skipped milestones");
    if (!count.ok()) return count.status();
    for (std::size_t i = 0; i < *count; ++i) info.skipped_milestones.push_back(U16(b, at + 2 * i));
    at += 2 * *count;
  }
  Status bad_flag;  // a gate record's skipped byte that is neither 0 nor 1
  if (version >= 3) {
    auto count = HeaderListCount(b, &at, kGateRecordBytes, "gate records");
    if (!count.ok()) return count.status();
    info.gate.reserve(*count);
    for (std::size_t i = 0; i < *count; ++i, at += kGateRecordBytes) {
      GateRecord r;
      r.milestone = U16(b, at);
      r.waited_s = F64(b, at + 2);
      r.required_hold_s = F64(b, at + 10);
      r.tolerance_deg = F64(b, at + 18);
      const unsigned char skipped = static_cast<unsigned char>(b[at + 26]);
      // Said once the checksum holds: a damaged byte is named as damage.
      if (skipped > 1 && bad_flag.ok()) {
        bad_flag = Status::Corrupt("header at byte " + std::to_string(at + 26) + ": gate record " +
                                   std::to_string(i + 1) +
                                   " has skipped = " + std::to_string(skipped) + "; it is 0 or 1");
      }
      r.skipped = skipped == 1;
      info.gate.push_back(r);
    }
  }
  if (version >= 4) {
    if (b.size() < at + 2) return HeaderCutShort(b.size());
    const std::uint16_t bits = U16(b, at);
    const auto worn = SegmentSet::FromBits(bits);
    // Said once the checksum holds, as for the flag above.
    if (!worn && bad_flag.ok()) {
      bad_flag = Status::Corrupt("header at byte " + std::to_string(at) + ": worn segments " +
                                 Hex32(bits) + " name segments past the " +
                                 std::to_string(kSegmentCount) + " there are");
    }
    info.worn = worn.value_or(SegmentSet::All());
    at += 2;
  }
  if (b.size() < at + kCrcBytes) return HeaderCutShort(b.size());
  const std::uint32_t stored = U32(b, at);
  const std::uint32_t computed = Crc32(b.substr(0, at));
  if (stored != computed) {
    return Status::Corrupt("header checksum at byte " + std::to_string(at) + " is " +
                           Hex32(stored) + " but the header's bytes give " + Hex32(computed));
  }
  if (!bad_flag.ok()) return bad_flag;
  if (Status s = ValidateInfo(info); !s.ok()) {
    return Status::Corrupt("header: " + s.message());
  }
  *size = at + kCrcBytes;
  return info;
}

// Reads the block at the start of `b`. A block that runs past the end of `b` but is consistent
// as far as it goes sets *size to 0 (incomplete); otherwise *size is the block's length and its
// frames are appended to *frames. *last_time_s carries the time order across blocks.
Status DecodeBlock(std::string_view b, std::size_t* size, double* last_time_s,
                   std::vector<Frame>* frames) {
  *size = 0;
  const std::size_t magic_seen = std::min(b.size(), kBlockMagic.size());
  if (b.substr(0, magic_seen) != kBlockMagic.substr(0, magic_seen)) {
    return Status::Corrupt("bad block magic (expected \"EMBK\")");
  }
  if (b.size() < 8) return Status::Ok();
  const std::uint32_t count = U32(b, 4);
  if (count > kMaxFramesPerBlock) {
    return Status::Corrupt("frame count " + std::to_string(count) + " is above the limit of " +
                           std::to_string(kMaxFramesPerBlock));
  }
  if (b.size() < kBlockHeaderBytes) return Status::Ok();
  const std::uint32_t length = U32(b, 8);
  if (length != count * kFrameBytes) {
    return Status::Corrupt("payload length " + std::to_string(length) + " does not match " +
                           std::to_string(count) + " frames of " + std::to_string(kFrameBytes) +
                           " bytes");
  }
  const std::size_t total = kBlockHeaderBytes + length + kCrcBytes;
  if (b.size() < total) return Status::Ok();
  const std::uint32_t stored = U32(b, kBlockHeaderBytes + length);
  const std::uint32_t computed = Crc32(b.substr(0, kBlockHeaderBytes + length));
  if (stored != computed) {
    return Status::Corrupt("checksum is " + Hex32(stored) + " but the block's bytes give " +
                           Hex32(computed));
  }
  frames->reserve(frames->size() + count);
  for (std::size_t i = 0; i < count; ++i) {
    std::size_t at = kBlockHeaderBytes + i * kFrameBytes;
    Frame f;
    f.time_s = F64(b, at);
    f.milestone = U32(b, at + 8);
    at += 12;
    for (Quat& q : f.pose) {
      q = Quat(F64(b, at), F64(b, at + 8), F64(b, at + 16), F64(b, at + 24));
      at += kQuatBytes;
    }
    if (Status s = ValidateFrame(f, *last_time_s); !s.ok()) {
      return Status::Corrupt("frame " + std::to_string(i) + ": " + s.message());
    }
    *last_time_s = f.time_s;
    frames->push_back(f);
  }
  *size = total;
  return Status::Ok();
}

std::string BlockPlace(std::size_t index, std::size_t offset) {
  return "block " + std::to_string(index) + " at byte " + std::to_string(offset);
}

// What a scan of a whole take file found.
struct Scan {
  TakeInfo info;
  std::size_t complete_bytes = 0;  // header and complete blocks
  std::size_t frames = 0;
  double last_time_s = 0;
};

// Decodes header and blocks; keeps the frames in *frames when it is not null.
Result<Scan> ScanTake(std::string_view bytes, std::vector<Frame>* frames, TakeReadReport* report) {
  Scan scan;
  std::size_t at = 0;
  auto info = DecodeHeader(bytes, &at);
  if (!info.ok()) return info.status();
  scan.info = std::move(*info);
  std::vector<Frame> scratch;
  std::vector<Frame>* out = frames ? frames : &scratch;
  std::size_t blocks = 0;
  while (at < bytes.size()) {
    if (!frames) scratch.clear();
    const std::size_t before = out->size();
    std::size_t size = 0;
    if (Status s = DecodeBlock(bytes.substr(at), &size, &scan.last_time_s, out); !s.ok()) {
      return s.WithContext(BlockPlace(blocks, at));
    }
    if (size == 0) break;  // incomplete last block
    // An unworn segment is the identity whatever was written for it (docs/conventions.md §11).
    if (!scan.info.worn.IsAll()) {
      for (std::size_t i = before; i < out->size(); ++i) KeepWorn(scan.info.worn, (*out)[i].pose);
    }
    scan.frames += out->size() - before;
    at += size;
    ++blocks;
  }
  scan.complete_bytes = at;
  if (report) {
    report->blocks = blocks;
    report->truncated_bytes = bytes.size() - at;
  }
  return scan;
}

Result<std::string> ReadFileBytes(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    const bool missing = errno == ENOENT;
    const std::string msg = OsError(path, "cannot open");
    return missing ? Status::NotFound(msg) : Status::Io(msg);
  }
  std::string bytes;
  char buf[1 << 16];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) bytes.append(buf, n);
  const bool failed = std::ferror(f);
  const std::string msg = failed ? OsError(path, "cannot read") : "";
  std::fclose(f);
  if (failed) return Status::Io(msg);
  return bytes;
}

Status WriteAll(std::FILE* f, std::string_view bytes, const std::string& path) {
  if (std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) {
    return Status::Io(OsError(path, "cannot write"));
  }
  return Status::Ok();
}

}  // namespace

std::uint32_t Crc32(std::string_view bytes) {
  std::uint32_t c = 0xFFFFFFFFu;
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  std::size_t n = bytes.size();
  for (; n >= 8; n -= 8, p += 8) {
    // The first four bytes as a little-endian word, whatever the host's order.
    const std::uint32_t lo = c ^ (std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8 |
                                  std::uint32_t{p[2]} << 16 | std::uint32_t{p[3]} << 24);
    c = kCrc[7][lo & 0xFF] ^ kCrc[6][(lo >> 8) & 0xFF] ^ kCrc[5][(lo >> 16) & 0xFF] ^
        kCrc[4][lo >> 24] ^ kCrc[3][p[4]] ^ kCrc[2][p[5]] ^ kCrc[1][p[6]] ^ kCrc[0][p[7]];
  }
  for (; n > 0; --n, ++p) c = kCrc[0][(c ^ *p) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::string EncodeFrameBlock(std::span<const Frame> frames) {
  if (frames.size() > kMaxFramesPerBlock) {
    std::fprintf(stderr, "EncodeFrameBlock: %zu frames, the limit is %zu\n", frames.size(),
                 kMaxFramesPerBlock);
    std::abort();
  }
  std::string out;
  out.reserve(kBlockHeaderBytes + frames.size() * kFrameBytes + kCrcBytes);
  ByteWriter w(out);
  w.Bytes(kBlockMagic);
  w.U32(static_cast<std::uint32_t>(frames.size()));
  w.U32(static_cast<std::uint32_t>(frames.size() * kFrameBytes));
  for (const Frame& f : frames) {
    w.F64(f.time_s);
    w.U32(f.milestone);
    for (const Quat& q : f.pose) {
      w.F64(q.w);
      w.F64(q.x);
      w.F64(q.y);
      w.F64(q.z);
    }
  }
  w.U32(Crc32(out));
  return out;
}

Result<std::vector<Frame>> DecodeFrameBlock(std::string_view bytes, double previous_time_s) {
  std::vector<Frame> frames;
  std::size_t size = 0;
  if (Status s = DecodeBlock(bytes, &size, &previous_time_s, &frames); !s.ok()) return s;
  if (size == 0) {
    return Status::Corrupt("the block is cut short: " + std::to_string(bytes.size()) +
                           " bytes are not a whole block");
  }
  if (size != bytes.size()) {
    return Status::Corrupt(std::to_string(bytes.size() - size) +
                           " bytes follow the end of the block at byte " + std::to_string(size));
  }
  return frames;
}

std::string EncodeTake(const Take& take) {
  std::string out;
  EncodeHeader(take.info, out);
  const std::span<const Frame> all(take.frames);
  for (std::size_t i = 0; i < all.size(); i += TakeWriter::kDefaultFramesPerBlock) {
    out += EncodeFrameBlock(
        all.subspan(i, std::min(TakeWriter::kDefaultFramesPerBlock, all.size() - i)));
  }
  return out;
}

Result<Take> DecodeTake(std::string_view bytes, TakeReadReport* report) {
  Take take;
  auto scan = ScanTake(bytes, &take.frames, report);
  if (!scan.ok()) return scan.status();
  take.info = std::move(scan->info);
  return take;
}

Result<Take> ReadTakeFile(const std::string& path, TakeReadReport* report) {
  auto bytes = ReadFileBytes(path);
  if (!bytes.ok()) return bytes.status();
  auto take = DecodeTake(*bytes, report);
  if (!take.ok()) return take.status().WithContext(path);
  return take;
}

Status WriteTakeFile(const std::string& path, const Take& take) {
  if (Status s = ValidateInfo(take.info); !s.ok()) return s;
  Take checked;
  checked.info = take.info;
  checked.frames = take.frames;
  double previous = 0;
  for (std::size_t i = 0; i < checked.frames.size(); ++i) {
    if (Status s = ValidateFrame(checked.frames[i], previous); !s.ok()) {
      return s.WithContext("frame " + std::to_string(i));
    }
    previous = checked.frames[i].time_s;
  }
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) return Status::Io(OsError(tmp, "cannot create"));
  Status s = WriteAll(f, EncodeTake(checked), tmp);
  if (s.ok() && (std::fflush(f) != 0 || ::fsync(::fileno(f)) != 0)) {
    s = Status::Io(OsError(tmp, "cannot write"));
  }
  if (std::fclose(f) != 0 && s.ok()) s = Status::Io(OsError(tmp, "cannot close"));
  if (s.ok() && std::rename(tmp.c_str(), path.c_str()) != 0) {
    s = Status::Io(OsError(path, "cannot rename the temporary file to it"));
  }
  if (!s.ok()) std::remove(tmp.c_str());
  return s;
}

TakeWriter::TakeWriter(std::FILE* file, std::string path, std::size_t frames_per_block)
    : file_(file), path_(std::move(path)), frames_per_block_(frames_per_block) {}

TakeWriter::~TakeWriter() {
  if (file_) (void)Close();
}

Result<std::unique_ptr<TakeWriter>> TakeWriter::Create(const std::string& path,
                                                       const TakeInfo& info,
                                                       std::size_t frames_per_block) {
  if (Status s = ValidateInfo(info); !s.ok()) return s;
  if (frames_per_block == 0 || frames_per_block > kMaxFramesPerBlock) {
    return Status::InvalidArgument("frames per block " + std::to_string(frames_per_block) +
                                   " is not in 1.." + std::to_string(kMaxFramesPerBlock));
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return Status::Io(OsError(path, "cannot create"));
  std::unique_ptr<TakeWriter> writer(new TakeWriter(f, path, frames_per_block));
  std::string header;
  EncodeHeader(info, header);
  if (Status s = WriteAll(f, header, path); !s.ok()) return s;
  if (std::fflush(f) != 0) return Status::Io(OsError(path, "cannot write"));
  return writer;
}

Result<std::unique_ptr<TakeWriter>> TakeWriter::OpenForAppend(const std::string& path,
                                                              TakeReadReport* report) {
  auto bytes = ReadFileBytes(path);
  if (!bytes.ok()) return bytes.status();
  TakeReadReport found;
  auto scan = ScanTake(*bytes, nullptr, &found);
  if (!scan.ok()) return scan.status().WithContext(path);
  if (found.truncated() && ::truncate(path.c_str(), static_cast<off_t>(scan->complete_bytes))) {
    return Status::Io(OsError(path, "cannot cut off the incomplete last block"));
  }
  std::FILE* f = std::fopen(path.c_str(), "ab");
  if (!f) return Status::Io(OsError(path, "cannot open for appending"));
  std::unique_ptr<TakeWriter> writer(new TakeWriter(f, path, kDefaultFramesPerBlock));
  writer->frames_written_ = scan->frames;
  writer->last_time_s_ = scan->last_time_s;
  if (report) *report = found;
  return writer;
}

Status TakeWriter::Append(const Frame& frame) {
  if (!broken_.ok()) return broken_;
  if (!file_) return Status::FailedPrecondition(path_ + ": the take writer is closed");
  Frame checked = frame;
  if (Status s = ValidateFrame(checked, last_time_s_); !s.ok()) {
    return s.WithContext("frame " + std::to_string(frames_written_));
  }
  pending_.push_back(checked);
  ++frames_written_;
  last_time_s_ = checked.time_s;
  if (pending_.size() >= frames_per_block_) return Flush();
  return Status::Ok();
}

Status TakeWriter::Flush(bool sync) {
  if (!broken_.ok()) return broken_;
  if (!file_) return Status::FailedPrecondition(path_ + ": the take writer is closed");
  if (!pending_.empty()) {
    broken_ = WriteAll(file_, EncodeFrameBlock(pending_), path_);
    pending_.clear();
  }
  if (broken_.ok() && std::fflush(file_) != 0) broken_ = Status::Io(OsError(path_, "cannot write"));
  if (broken_.ok() && sync && ::fsync(::fileno(file_)) != 0) {
    broken_ = Status::Io(OsError(path_, "cannot sync"));
  }
  return broken_;
}

Status TakeWriter::Close() {
  if (!file_) return broken_;
  Status s = Flush();
  if (std::fclose(file_) != 0 && s.ok()) s = Status::Io(OsError(path_, "cannot close"));
  file_ = nullptr;
  return s;
}

}  // namespace emotion
