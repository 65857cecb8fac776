// The log-in file that `emotionctl login` writes and the agent reads.
#include "token_file.h"

#include <catch2/catch.hpp>
#include <cstdio>

#include "temp_dir.h"

namespace emotion::agent {
namespace {

TEST_CASE("Token file: two lines, bounded, checked", "[token]") {
  emotion::testing::TempDir dir;
  auto write = [&](const std::string& text) {
    std::FILE* f = std::fopen(dir.file("token").c_str(), "wb");
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
    return ReadTokenFile(dir.file("token"));
  };
  auto ok = write("127.0.0.1:50051\nabc-DEF_123\n");
  REQUIRE(ok.ok());
  CHECK(ok->server == "127.0.0.1:50051");
  CHECK(ok->token == "abc-DEF_123");
  CHECK(write("127.0.0.1:50051\r\nabc\r\n")->token == "abc");
  CHECK_FALSE(write("127.0.0.1:50051\n").ok());
  CHECK_FALSE(write("127.0.0.1:50051\nab c\n").ok());
  CHECK_FALSE(write(std::string(5000, 'a')).ok());
  auto missing = ReadTokenFile(dir.file("none"));
  REQUIRE_FALSE(missing.ok());
  CHECK_THAT(missing.status().message(), Catch::Contains("emotionctl login"));
}

}  // namespace
}  // namespace emotion::agent
