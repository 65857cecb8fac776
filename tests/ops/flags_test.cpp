// The command-line parser every program uses (ops/flags.h): values into an options struct, both
// spellings of a value, switches, numbers in range and out, the words after the flags, --help,
// and the mistakes a person makes at a prompt, each said with the flag it concerns.
#include "ops/flags.h"

#include <catch2/catch.hpp>
#include <chrono>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace emotion::testing {
namespace {

struct Options {
  std::string listen = "127.0.0.1:50051";
  bool remote = false;
  bool fsync = true;
  std::int64_t max_bytes = 0;
  int quota_hours = 10;
  double rate_hz = 50;
  std::chrono::milliseconds interval{50};
  std::vector<std::string> rest;
};

struct Parsed {
  Status status;
  Options options;
  bool help = false;
  std::string usage;
  bool listen_given = false;
};

Parsed Parse(std::vector<const char*> args, bool with_rest = false) {
  Parsed p;
  ops::Flags flags("emotion-test", "usage: emotion-test [options]");
  flags.Text("--listen", &p.options.listen, "HOST:PORT", "where to listen")
      .Switch("--allow-remote", &p.options.remote, "listen anywhere")
      .Switch("--synchronous-normal", &p.options.fsync, "no fsync per commit", false)
      .Integer(
          "--db-max-mb", 1, 16777216, [&](std::int64_t mb) { p.options.max_bytes = mb << 20; }, "N",
          "at most N MiB")
      .Integer("--patient-quota-hours", &p.options.quota_hours, 1, 100000, "N", "hours a patient")
      .Number("--rate", &p.options.rate_hz, 0.1, 1000, "HZ", "events a second")
      .Integer(
          "--commit-interval-ms", 0, 10000,
          [&](std::int64_t ms) { p.options.interval = std::chrono::milliseconds(ms); }, "N",
          "between two commits")
      .Note("The database is docs/storage.md's.");
  if (with_rest) flags.Rest(&p.options.rest);
  args.insert(args.begin(), "emotion-test");
  p.status = flags.Parse(static_cast<int>(args.size()), args.data());
  p.help = flags.help();
  p.usage = flags.Usage();
  p.listen_given = flags.given("--listen");
  return p;
}

TEST_CASE("flags: values, switches and numbers land in the options, the rest stays as it was",
          "[ops]") {
  const Parsed p = Parse({"--listen", "0.0.0.0:9", "--allow-remote", "--synchronous-normal",
                          "--db-max-mb=3", "--patient-quota-hours", "+7", "--rate", "2.5"});
  REQUIRE(p.status.ok());
  CHECK(p.options.listen == "0.0.0.0:9");
  CHECK(p.listen_given);
  CHECK(p.options.remote);
  CHECK_FALSE(p.options.fsync);
  CHECK(p.options.max_bytes == 3 << 20);
  CHECK(p.options.quota_hours == 7);
  CHECK(p.options.rate_hz == 2.5);
  CHECK(p.options.interval == std::chrono::milliseconds(50));  // not given: the default

  const Parsed none = Parse({});
  REQUIRE(none.status.ok());
  CHECK(none.options.listen == "127.0.0.1:50051");
  CHECK_FALSE(none.listen_given);
  CHECK_FALSE(none.options.remote);
  CHECK(none.options.fsync);
}

TEST_CASE("flags: a negative number is a flag's value, and a short flag takes one too", "[ops]") {
  double drift = 0;
  std::string out;
  ops::Flags flags("emotion-test", "usage: emotion-test [options]");
  flags.Number("--drift", &drift, -3600, 3600, "DEG", "drift").Text("-o", &out, "FILE", "output");
  const char* argv[] = {"emotion-test", "--drift", "-2.5", "-o", "x.take"};
  REQUIRE(flags.Parse(5, argv).ok());
  CHECK(drift == -2.5);
  CHECK(out == "x.take");
  CHECK(flags.Usage().find("  -o FILE") != std::string::npos);
  CHECK(flags.given("-o"));
  const char* to_stdout[] = {"emotion-test", "-o", "-", "--drift", "-.5"};
  REQUIRE(flags.Parse(5, to_stdout).ok());
  CHECK(out == "-");
  CHECK(drift == -0.5);
}

TEST_CASE("flags: a number out of range or not a number names the flag, its range and the value",
          "[ops]") {
  CHECK(Parse({"--db-max-mb", "0"}).status.message() ==
        "--db-max-mb needs a whole number from 1 to 16777216, not '0'");
  CHECK(Parse({"--db-max-mb", "16777217"}).status.message() ==
        "--db-max-mb needs a whole number from 1 to 16777216, not '16777217'");
  CHECK(Parse({"--patient-quota-hours", "3h"}).status.message() ==
        "--patient-quota-hours needs a whole number from 1 to 100000, not '3h'");
  CHECK(Parse({"--patient-quota-hours", "99999999999999999999"})
            .status.message()
            .find("from 1 to 100000") != std::string::npos);
  CHECK(Parse({"--rate", "nan"}).status.message() ==
        "--rate needs a number from 0.1 to 1000, not 'nan'");
  CHECK(Parse({"--rate", "1e9"}).status.code() == ErrorCode::kInvalidArgument);
  CHECK(Parse({"--rate", ""}).status.code() == ErrorCode::kInvalidArgument);
  // A value is never cut short silently: a long one is shown with its start.
  const std::string long_value(100, '9');
  CHECK(Parse({"--db-max-mb", long_value.c_str()}).status.message().find("...'") !=
        std::string::npos);
}

TEST_CASE("flags: an unknown flag, a missing value, a flag twice, an abbreviation, a stray word",
          "[ops]") {
  const Parsed unknown = Parse({"--lisen", "x"});
  CHECK(unknown.status.code() == ErrorCode::kInvalidArgument);
  CHECK(unknown.status.message().find("--lisen") != std::string::npos);
  const Parsed missing = Parse({"--listen"});
  CHECK(missing.status.code() == ErrorCode::kInvalidArgument);
  CHECK(missing.status.message().find("--listen") != std::string::npos);
  const Parsed twice = Parse({"--listen", "a:1", "--listen", "b:2"});
  CHECK(twice.status.code() == ErrorCode::kInvalidArgument);
  CHECK(twice.status.message().find("--listen") != std::string::npos);
  // No guessing: --allow is not --allow-remote.
  CHECK_FALSE(Parse({"--allow"}).status.ok());
  CHECK(Parse({"--allow-remote", "stray"}).status.message() ==
        "'stray' is not a flag; flags begin with --");
  // A failed parse writes nothing half way: the options keep their defaults.
  const Parsed bad = Parse({"--allow-remote", "--listen", "x:1", "--db-max-mb", "0"});
  CHECK_FALSE(bad.status.ok());
  CHECK_FALSE(bad.options.remote);
  CHECK(bad.options.listen == "127.0.0.1:50051");
}

TEST_CASE("flags: a value a function takes or refuses, once or repeated", "[ops]") {
  std::vector<std::string> proxies;
  std::string address;
  auto parse = [&](std::vector<const char*> args) {
    proxies.clear();
    address.clear();
    ops::Flags flags("emotion-test", "usage: emotion-test [options]");
    flags
        .Value(
            "--trusted-proxy",
            [&](const std::string& v) {
              if (v.find_first_not_of("0123456789.") != std::string::npos)
                return Status::InvalidArgument("--trusted-proxy " + v + ": not an IP address");
              proxies.push_back(v);
              return Status::Ok();
            },
            "ADDRESS", "a proxy", true)
        .Value(
            "--metrics-listen",
            [&](const std::string& v) {
              address = "127.0.0.1:" + v;
              return Status::Ok();
            },
            "PORT", "metrics");
    args.insert(args.begin(), "emotion-test");
    return flags.Parse(static_cast<int>(args.size()), args.data());
  };
  REQUIRE(
      parse({"--trusted-proxy", "10.0.0.1", "--metrics-listen", "9", "--trusted-proxy=10.0.0.2"})
          .ok());
  CHECK(proxies == std::vector<std::string>{"10.0.0.1", "10.0.0.2"});
  CHECK(address == "127.0.0.1:9");
  CHECK(parse({"--trusted-proxy", "proxy.local"}).message() ==
        "--trusted-proxy proxy.local: not an IP address");
  CHECK_FALSE(parse({"--metrics-listen", "1", "--metrics-listen", "2"}).ok());
}

TEST_CASE("flags: the words after the flags, for commands that take them", "[ops]") {
  const Parsed p = Parse({"take", "--listen", "h:1", "import", "file.mtb"}, true);
  REQUIRE(p.status.ok());
  CHECK(p.options.rest == std::vector<std::string>{"take", "import", "file.mtb"});
  CHECK(p.options.listen == "h:1");
}

TEST_CASE("flags: --help and -h ask for the usage, which lists every flag with its help", "[ops]") {
  for (const char* ask : {"--help", "-h"}) {
    const Parsed p = Parse({ask, "--db-max-mb", "0"});
    CHECK(p.status.ok());  // nothing else is checked
    CHECK(p.help);
  }
  const std::string usage = Parse({}).usage;
  CHECK(usage.rfind("usage: emotion-test [options]\n", 0) == 0);
  // Every help text starts in one column, two spaces or more after the widest flag, and no line
  // ends in a space.
  CHECK(usage.find(" \n") == std::string::npos);
  CHECK(usage.find("  --patient-quota-hours N  hours a patient") != std::string::npos);
  std::set<std::size_t> help_columns;
  std::istringstream lines(usage);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("  -", 0) != 0) continue;
    const std::size_t gap = line.find("  ", 2);
    REQUIRE(gap != std::string::npos);
    help_columns.insert(line.find_first_not_of(' ', gap));
  }
  CHECK(help_columns.size() == 1);
  for (const char* line :
       {"--listen HOST:PORT", "where to listen", "--allow-remote", "--db-max-mb N", "at most N MiB",
        "--rate HZ", "--help", "The database is docs/storage.md's."}) {
    CHECK(usage.find(line) != std::string::npos);
  }
}

}  // namespace
}  // namespace emotion::testing
