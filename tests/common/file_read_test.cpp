// ReadFileAtMost and ReadDescriptorAtMost on real files, a directory, a pipe and /dev/zero.
#include "emotion/file_read.h"

#include <sys/stat.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdint>
#include <cstdio>
#include <string>

#include "temp_dir.h"

using namespace emotion;

namespace {

void Write(const std::string& path, const std::string& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  REQUIRE(f != nullptr);
  REQUIRE(std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size());
  REQUIRE(std::fclose(f) == 0);
}

std::string Pattern(std::size_t n) {
  std::string s(n, '\0');
  for (std::size_t i = 0; i < n; ++i) s[i] = static_cast<char>((i * 131 + i / 977) & 0xFF);
  return s;
}

}  // namespace

TEST_CASE("ReadFileAtMost: up to the limit whole, one byte over refused with the path") {
  testing::TempDir dir;
  const std::string path = dir.file("data.bin");
  // Larger than one 64 KiB read, and not a multiple of it.
  const std::string bytes = Pattern(200 * 1024 + 17);
  Write(path, bytes);

  auto exact = ReadFileAtMost(path, bytes.size());
  REQUIRE(exact.ok());
  CHECK(*exact == bytes);
  auto roomy = ReadFileAtMost(path, bytes.size() * 4);
  REQUIRE(roomy.ok());
  CHECK(*roomy == bytes);
  auto unbounded = ReadFileAtMost(path, SIZE_MAX);  // limit + 1 must not wrap to 0
  REQUIRE(unbounded.ok());
  CHECK(*unbounded == bytes);

  auto over = ReadFileAtMost(path, bytes.size() - 1);
  REQUIRE_FALSE(over.ok());
  CHECK(over.status().code() == ErrorCode::kInvalidArgument);
  CHECK_THAT(over.status().message(), Catch::Contains(path));
  CHECK_THAT(over.status().message(), Catch::Contains(std::to_string(bytes.size() - 1)));

  Write(path, "");
  auto empty = ReadFileAtMost(path, 0);
  REQUIRE(empty.ok());
  CHECK(empty->empty());
  Write(path, "x");
  CHECK(ReadFileAtMost(path, 0).status().code() == ErrorCode::kInvalidArgument);
}

TEST_CASE("ReadFileAtMost: a missing file, a folder, an unreadable file") {
  testing::TempDir dir;
  auto missing = ReadFileAtMost(dir.file("none"), 100);
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.status().code() == ErrorCode::kNotFound);
  CHECK_THAT(missing.status().message(), Catch::Contains(dir.file("none")));

  auto folder = ReadFileAtMost(dir.path().string(), 100);
  REQUIRE_FALSE(folder.ok());
  CHECK(folder.status().code() == ErrorCode::kInvalidArgument);
  CHECK_THAT(folder.status().message(), Catch::Contains("directory"));

  const std::string locked = dir.file("locked");
  Write(locked, "secret");
  REQUIRE(::chmod(locked.c_str(), 0) == 0);
  if (::geteuid() != 0) {  // root reads it anyway
    auto refused = ReadFileAtMost(locked, 100);
    REQUIRE_FALSE(refused.ok());
    CHECK(refused.status().code() == ErrorCode::kIo);
    CHECK_THAT(refused.status().message(), Catch::Contains(locked));
  }
}

TEST_CASE("ReadFileAtMost: a device that never ends is refused once past the limit") {
  // Read whole, /dev/zero would fill memory; bounded, it is refused after limit + 1 bytes.
  auto zeros = ReadFileAtMost("/dev/zero", 1 << 20);
  REQUIRE_FALSE(zeros.ok());
  CHECK(zeros.status().code() == ErrorCode::kInvalidArgument);
  CHECK_THAT(zeros.status().message(), Catch::Contains("/dev/zero"));
}

TEST_CASE("ReadDescriptorAtMost: a pipe read to its end, in pieces, and its bound") {
  int fds[2];
  REQUIRE(::pipe(fds) == 0);
  const std::string bytes = Pattern(3000);
  // A pipe's buffer holds this much, so one thread can write it all and close.
  REQUIRE(::write(fds[1], bytes.data(), bytes.size()) == static_cast<ssize_t>(bytes.size()));
  ::close(fds[1]);
  auto all = ReadDescriptorAtMost(fds[0], "the pipe", 5000);
  ::close(fds[0]);
  REQUIRE(all.ok());
  CHECK(*all == bytes);

  REQUIRE(::pipe(fds) == 0);
  REQUIRE(::write(fds[1], bytes.data(), bytes.size()) == static_cast<ssize_t>(bytes.size()));
  ::close(fds[1]);
  auto over = ReadDescriptorAtMost(fds[0], "the pipe", 2999);
  ::close(fds[0]);
  REQUIRE_FALSE(over.ok());
  CHECK_THAT(over.status().message(), Catch::Contains("the pipe"));
}
