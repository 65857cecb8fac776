// The log-in file that `emotionctl login` writes and the agent and the client read.
#include "emotion/client/token_file.h"

#include <sys/stat.h>

#include <catch2/catch.hpp>
#include <cstdio>

#include "temp_dir.h"

namespace emotion::client {
namespace {

TEST_CASE("token file: two lines, bounded, checked") {
  testing::TempDir dir;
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
  CHECK(write("127.0.0.1:50051\nabc")->token == "abc");  // no final newline
  CHECK(write("127.0.0.1:50051\n").status().code() == ErrorCode::kInvalidArgument);
  CHECK(write("\nabc\n").status().code() == ErrorCode::kInvalidArgument);
  CHECK(write("127.0.0.1:50051\nab c\n").status().code() == ErrorCode::kInvalidArgument);
  CHECK(write("127.0.0.1:50051\nab\x01"
              "c\n")
            .status()
            .code() == ErrorCode::kInvalidArgument);
  auto big = write(std::string(5000, 'a'));
  REQUIRE_FALSE(big.ok());
  CHECK_THAT(big.status().message(), Catch::Contains("4 KiB"));
  auto missing = ReadTokenFile(dir.file("none"));
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.status().code() == ErrorCode::kNotFound);
  CHECK_THAT(missing.status().message(), Catch::Contains("emotionctl login"));
}

TEST_CASE("token file: written 0600 into a new folder, read back, replaced whole") {
  testing::TempDir dir;
  const std::string path = dir.file("config/emotion/token");
  REQUIRE(WriteTokenFile(path, {"clinic:50051", "first-token"}).ok());
  struct stat st {};
  REQUIRE(stat(path.c_str(), &st) == 0);
  CHECK((st.st_mode & 0777) == 0600);
  REQUIRE(WriteTokenFile(path, {"clinic:50051", "second-token"}).ok());
  auto read = ReadTokenFile(path);
  REQUIRE(read.ok());
  CHECK(read->server == "clinic:50051");
  CHECK(read->token == "second-token");
  CHECK(stat((path + ".tmp").c_str(), &st) != 0);  // nothing left behind
  // A folder where the file should be: an error, not a crash.
  CHECK(WriteTokenFile(dir.path().string(), {"s", "t"}).code() == ErrorCode::kIo);
}

TEST_CASE("token file: the default path follows XDG_CONFIG_HOME, then HOME") {
  const char* xdg = std::getenv("XDG_CONFIG_HOME");
  const std::string saved_xdg = xdg ? xdg : "";
  setenv("XDG_CONFIG_HOME", "/x/config", 1);
  CHECK(DefaultTokenPath() == "/x/config/emotion/token");
  unsetenv("XDG_CONFIG_HOME");
  const char* home = std::getenv("HOME");
  if (home && *home) CHECK(DefaultTokenPath() == std::string(home) + "/.config/emotion/token");
  if (xdg) setenv("XDG_CONFIG_HOME", saved_xdg.c_str(), 1);
}

}  // namespace
}  // namespace emotion::client
