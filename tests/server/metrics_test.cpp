// The server's metrics (docs/operations.md, "Metrics"), scraped over HTTP from the real listener
// while a real live session runs: the numbers move as the session does, and no label names a
// patient, an account or a session. And the form of a log line (ops/log.h; the programs' own
// lines are read by tests/deploy/monitoring_test.py).
#include "ops/metrics.h"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <catch2/catch.hpp>
#include <chrono>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>

#include "emotion/routine.h"
#include "emotion/synthetic.h"
#include "ops/log.h"
#include "server/server.h"
#include "server_fixture.h"
#include "temp_dir.h"
#include "test_agent.h"
#include "test_watcher.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

// GET /metrics on 127.0.0.1:port; the status and the body.
std::pair<int, std::string> Scrape(int port, const std::string& target = "/metrics") {
  namespace http = boost::beast::http;
  boost::asio::io_context io;
  boost::beast::tcp_stream stream(io);
  stream.connect(boost::asio::ip::tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"),
                                                static_cast<unsigned short>(port)));
  stream.expires_after(10s);
  http::request<http::empty_body> req{http::verb::get, target, 11};
  req.set(http::field::host, "127.0.0.1");
  http::write(stream, req);
  boost::beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(stream, buffer, res);
  return {res.result_int(), res.body()};
}

// The value of the sample `series` (a name with its labels as exposed, `name{a="b"}`), or none.
std::optional<double> Sample(const std::string& body, const std::string& series) {
  std::istringstream lines(body);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind(series + " ", 0) == 0) return std::stod(line.substr(series.size() + 1));
  }
  return std::nullopt;
}

double Value(int port, const std::string& series) {
  const auto [status, body] = Scrape(port);
  REQUIRE(status == 200);
  const std::optional<double> v = Sample(body, series);
  INFO(series);
  REQUIRE(v);
  return *v;
}

bool Eventually(const std::function<bool()>& what, std::chrono::milliseconds timeout = 10s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (what()) return true;
    std::this_thread::sleep_for(20ms);
  }
  return what();
}

}  // namespace

TEST_CASE("metrics: --metrics-listen spellings, a bare port on loopback, bad ones named") {
  CHECK(*ops::ListenAddress("9464") == "127.0.0.1:9464");
  CHECK(*ops::ListenAddress("0.0.0.0:9464") == "0.0.0.0:9464");
  CHECK(*ops::ListenAddress("[::1]:0") == "[::1]:0");
  CHECK(*ops::ListenAddress("localhost:9464") == "localhost:9464");
  for (const char* bad : {"", "x", "127.0.0.1:", "127.0.0.1:70000", ":9464", "::1:9464",
                          "[::1:9464", "host name:9464", "127.0.0.1:94a"}) {
    INFO(bad);
    const auto address = ops::ListenAddress(bad);
    REQUIRE_FALSE(address.ok());
    CHECK_THAT(address.status().message(), Catch::Contains("--metrics-listen"));
  }
  // A server whose metrics cannot listen does not start, and says where.
  TempDir dir;
  server::ServerOptions o;
  o.db_path = (dir.path() / "emotion.db").string();
  o.listen = "127.0.0.1:0";
  o.metrics_listen = "999999";
  auto refused = server::Server::Start(o);
  REQUIRE_FALSE(refused.ok());
  CHECK_THAT(refused.status().message(), Catch::Contains("--metrics-listen '999999'"));
}

TEST_CASE("metrics: a scrape during a live session shows it, its frames, its watcher and its end") {
  TestServer server([](server::ServerOptions& o) { o.metrics_listen = "127.0.0.1:0"; });
  const int port = server.server().metrics_port();
  REQUIRE(port > 0);
  CHECK(Scrape(port, "/nothing").first == 404);

  server.CreateAccount("pat", v1::ROLE_PLAYER);
  const double ok_before = Value(port, R"(emotion_sign_ins_total{outcome="ok"})");
  const std::string token = server.Login("pat");
  {
    auto accounts = server.accounts();
    auto ctx = Ctx("");
    v1::LoginRequest req;
    req.set_name("pat");
    req.set_password("not the password");
    v1::LoginResponse out;
    REQUIRE_FALSE(accounts->Login(ctx.get(), req, &out).ok());
  }
  CHECK(Value(port, R"(emotion_sign_ins_total{outcome="ok"})") == ok_before + 1);
  CHECK(Value(port, R"(emotion_sign_ins_total{outcome="refused"})") == 1);
  CHECK(Value(port, R"(emotion_live_sessions{mode="live"})") == 0);

  const v1::Session started = server.StartSession(token, v1::SESSION_MODE_LIVE);
  auto sessions = server.sessions();
  auto routine = BuiltinRoutine("sun-salutation");
  REQUIRE(routine.ok());
  const Take player = MakeSyntheticPlayer(MakeExpertTake(*routine), SyntheticPlayerOptions{});
  TestWatcher watcher(*sessions, token, started.id());
  TestAgent agent(*sessions, token, started.id());
  REQUIRE(agent.ready());
  // The routine followed to its end on a thread of its own, scraped while it runs: one live
  // session with its agent and its watcher, frames coming in and stored, commits timed.
  std::string failed;
  std::thread follower([&] {
    try {
      FollowCoach(agent, player);
    } catch (const std::exception& e) {
      failed = e.what();
    }
  });
  const bool seen_running = Eventually([&] {
    return Value(port, R"(emotion_live_sessions{mode="live"})") == 1 &&
           Value(port, R"(emotion_open_streams{kind="agent"})") == 1 &&
           Value(port, R"(emotion_open_streams{kind="watcher"})") == 1 &&
           Value(port, R"(emotion_frames_total{stage="stored"})") > 0 &&
           Value(port, "emotion_writer_commit_seconds_count") >= 1;
  });
  follower.join();
  REQUIRE(failed.empty());
  CHECK(seen_running);
  CHECK(Value(port, R"(emotion_live_sessions{mode="calibrate"})") == 0);
  CHECK(Value(port, "emotion_leases_held") == 0);  // one server, no leases
  REQUIRE(agent.WaitForMilestone(v1::MilestoneEvent::KIND_FINISHED, 0, 10s));
  // Every frame the session took was counted in once and stored once, once the writer's queue
  // is empty (the last frames may still be on their way to the disk); the feedback was timed.
  CHECK(Eventually([&] { return Value(port, "emotion_writer_queue_frames") == 0; }));
  const std::uint64_t durable = server.GetSession(token, started.id()).durable_sequence();
  CHECK(durable > 100);
  CHECK(Value(port, R"(emotion_frames_total{stage="received"})") == static_cast<double>(durable));
  CHECK(Value(port, R"(emotion_frames_total{stage="stored"})") == static_cast<double>(durable));
  CHECK(Eventually([&] { return Value(port, "emotion_feedback_seconds_count") == 1; }));
  CHECK(Value(port, R"(emotion_storage_errors_total{part="writer"})") == 0);
  REQUIRE(agent.Finish().ok());
  watcher.Cancel();
  CHECK(Eventually([&] { return Value(port, R"(emotion_live_sessions{mode="live"})") == 0; }));
  CHECK(Value(port, R"(emotion_open_streams{kind="agent"})") == 0);

  // Bounded labels: no account name, no id of a session or an account. A histogram's bucket
  // bounds (le) and a summary's quantiles are the only numbers.
  std::istringstream lines(Scrape(port).second);
  const std::regex label(R"re(([a-z_]+)="([^"]*)")re");
  std::size_t samples = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.empty() || line[0] == '#') continue;
    ++samples;
    for (std::sregex_iterator it(line.begin(), line.end(), label), end; it != end; ++it) {
      const std::string name = (*it)[1], value = (*it)[2];
      INFO(line);
      CHECK(value.find("pat") == std::string::npos);
      if (name != "le" && name != "quantile") {
        CHECK_FALSE(std::regex_match(value, std::regex("[0-9.]+")));
      }
    }
  }
  CHECK(samples > 30);
}

TEST_CASE("metrics: a session refused by a patient's quota is counted by the quota") {
  TestServer server([](server::ServerOptions& o) {
    o.metrics_listen = "127.0.0.1:0";
    o.service.max_sessions_per_patient_per_day = 1;
  });
  const int port = server.server().metrics_port();
  server.CreateAccount("pat", v1::ROLE_PLAYER);
  const std::string token = server.Login("pat");
  const v1::Session first = server.StartSession(token, v1::SESSION_MODE_LIVE);
  auto sessions = server.sessions();
  {
    auto ctx = Ctx(token);
    v1::EndSessionRequest end;
    end.set_session_id(first.id());
    v1::Session out;
    REQUIRE(sessions->EndSession(ctx.get(), end, &out).ok());
  }
  auto ctx = Ctx(token);
  v1::StartSessionRequest req;
  req.set_routine_id("sun-salutation");
  req.set_mode(v1::SESSION_MODE_LIVE);
  v1::Session out;
  CHECK(sessions->StartSession(ctx.get(), req, &out).error_code() ==
        grpc::StatusCode::RESOURCE_EXHAUSTED);
  CHECK(Value(port, R"(emotion_quota_refusals_total{quota="sessions_per_day"})") == 1);
  CHECK(Value(port, R"(emotion_quota_refusals_total{quota="stored_frames"})") == 0);
}

TEST_CASE("logs: a line is the message, then its event and keys, one line whatever they hold") {
  CHECK(ops::FormatLine("emotion-server", "lease_taken_over", "took session 12 over from b:1",
                        {{"session", "12"}, {"replica", "b:1"}}) ==
        "emotion-server: took session 12 over from b:1 event=lease_taken_over session=12 "
        "replica=b:1");
  // A value with a space, a quote, an equals sign or a control character is quoted and escaped;
  // an empty one is "". A message's newlines become spaces: a line is one event.
  CHECK(
      ops::FormatLine("emotion-web", "handler_failed", "GET /x failed:\nboom",
                      {{"path", "/a b"}, {"why", "say \"no\""}, {"q", "a=b"}, {"e", ""}}) ==
      "emotion-web: GET /x failed: boom event=handler_failed path=\"/a b\" why=\"say \\\"no\\\"\" "
      "q=\"a=b\" e=\"\"");
  CHECK(ops::FormatLine("p", "e", "m", {{"v", "one\ntwo\tthree"}}) ==
        "p: m event=e v=\"one\\ntwo three\"");
}

}  // namespace emotion::testing
