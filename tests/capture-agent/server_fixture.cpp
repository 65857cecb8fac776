#include "server_fixture.h"

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <thread>

#include "capture-agent/sources/sim/sim_source.h"
#include "emotion/take_file.h"
#include "emotion/v1/sessions.grpc.pb.h"

namespace emotion::agent::testing {

using Clock = std::chrono::steady_clock;

namespace {
std::string g_ca_pem;  // TrustCa
}  // namespace

void TrustCa(const std::string& pem) { g_ca_pem = pem; }

std::shared_ptr<grpc::Channel> Channel(const std::string& address) {
  if (g_ca_pem.empty()) return grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs = g_ca_pem;
  return grpc::CreateChannel(address, grpc::SslCredentials(ssl));
}

std::string LoginAs(v1::Accounts::Stub& accounts, const std::string& name,
                    const std::string& password) {
  grpc::ClientContext ctx;
  v1::LoginRequest req;
  req.set_name(name);
  req.set_password(password);
  v1::LoginResponse resp;
  const grpc::Status st = accounts.Login(&ctx, req, &resp);
  INFO(st.error_message());
  REQUIRE(st.ok());
  return resp.token();
}

void Register(const std::string& address, const std::string& name, v1::Role role) {
  auto accounts = v1::Accounts::NewStub(Channel(address));
  const std::string admin = LoginAs(*accounts, "admin", "admin-password-1");
  grpc::ClientContext ctx;
  Authorize(ctx, admin);
  v1::RegisterRequest req;
  req.set_name(name);
  req.set_password(name + "-password-1");
  req.set_role(role);
  req.set_display_name(name);
  v1::Account account;
  const grpc::Status st = accounts->Register(&ctx, req, &account);
  INFO(st.error_message());
  REQUIRE(st.ok());
}

Player MakePlayerWithSession(const std::string& address, bool start_session) {
  Register(address, "player1", v1::ROLE_PLAYER);
  auto accounts = v1::Accounts::NewStub(Channel(address));
  Player p;
  p.token = LoginAs(*accounts, "player1", "player1-password-1");
  if (start_session) {
    auto sessions = v1::Sessions::NewStub(Channel(address));
    grpc::ClientContext ctx;
    Authorize(ctx, p.token);
    v1::StartSessionRequest req;
    req.set_routine_id("sun-salutation");
    req.set_mode(v1::SESSION_MODE_LIVE);
    v1::Session session;
    const grpc::Status st = sessions->StartSession(&ctx, req, &session);
    INFO(st.error_message());
    REQUIRE(st.ok());
    p.session_id = session.id();
  }
  return p;
}

bool SessionFinished(const std::string& address, const Player& p) {
  auto history = v1::History::NewStub(Channel(address));
  grpc::ClientContext ctx;
  Authorize(ctx, p.token);
  v1::GetSessionRequest req;
  req.set_session_id(p.session_id);
  v1::Session s;
  return history->GetSession(&ctx, req, &s).ok() && s.state() == v1::SESSION_STATE_FINISHED;
}

std::vector<v1::TakeFrame> StoredTake(const std::string& address, const Player& p) {
  auto history = v1::History::NewStub(Channel(address));
  std::vector<v1::TakeFrame> out;
  std::uint64_t after = 0;
  for (;;) {
    grpc::ClientContext ctx;
    Authorize(ctx, p.token);
    v1::GetTakeRequest req;
    req.set_session_id(p.session_id);
    req.set_after_sequence(after);
    req.set_max_frames(10000);
    v1::GetTakeResponse resp;
    const grpc::Status st = history->GetTake(&ctx, req, &resp);
    INFO(st.error_message());
    REQUIRE(st.ok());
    out.insert(out.end(), resp.frames().begin(), resp.frames().end());
    if (resp.next_after_sequence() == 0) return out;
    after = resp.next_after_sequence();
  }
}

void CheckCompleteAndEqualToSpool(const std::vector<v1::TakeFrame>& stored,
                                  const std::string& spool_path) {
  Result<Take> spooled = ReadTakeFile(spool_path);
  REQUIRE(spooled.ok());
  REQUIRE(stored.size() == spooled->frames.size());
  CheckEqualToSpoolStart(stored, spool_path);
}

void CheckEqualToSpoolStart(const std::vector<v1::TakeFrame>& stored,
                            const std::string& spool_path) {
  Result<Take> spooled = ReadTakeFile(spool_path);
  REQUIRE(spooled.ok());
  REQUIRE(stored.size() <= spooled->frames.size());
  for (std::size_t i = 0; i < stored.size(); ++i) {
    const v1::PoseFrame& f = stored[i].frame();
    INFO("frame " << i);
    REQUIRE(f.sequence() == i + 1);
    const Frame& s = spooled->frames[i];
    REQUIRE(f.sensor_time_s() == Approx(s.time_s).margin(1e-9));
    REQUIRE(f.segments_size() == 10);
    for (int k = 0; k < 10; ++k) {
      const Quat q(f.segments(k).w(), f.segments(k).x(), f.segments(k).y(), f.segments(k).z());
      REQUIRE(GeodesicAngleDeg(q, s.pose[static_cast<std::size_t>(k)]) < 0.01);
    }
  }
}

UploaderOptions FastUploadOptions(const std::string& address, const std::string& token) {
  UploaderOptions up;
  up.server = address;
  up.token = token;
  up.agent_id = "agent-test";
  up.min_backoff = std::chrono::milliseconds(50);
  up.max_backoff = std::chrono::milliseconds(200);
  up.no_session_poll = std::chrono::milliseconds(100);
  return up;
}

std::unique_ptr<Agent> MakeAgent(const std::string& spool, const std::string& address,
                                 const std::string& token, std::vector<std::string>* notices,
                                 std::mutex* mu, double tempo) {
  SimOptions sim;
  sim.noise_deg = 0.2;  // every frame different, so a misplaced frame would show
  sim.tempo = tempo;
  sim.reaction_s = tempo < 1 ? 0.1 : sim.reaction_s;
  return MakeAgent(spool, address, token, notices, mu, sim);
}

std::unique_ptr<Agent> MakeAgent(const std::string& spool, const std::string& address,
                                 const std::string& token, std::vector<std::string>* notices,
                                 std::mutex* mu, const SimOptions& sim) {
  auto source = SimSource::Create(sim);
  REQUIRE(source.ok());
  AgentOptions o;
  o.spool_path = spool;
  o.upload = FastUploadOptions(address, token);
  o.notice = [notices, mu](const std::string& text) {
    std::lock_guard lock(*mu);
    notices->push_back(text);
  };
  auto agent = Agent::Create(std::move(o), std::move(*source), SensorMap{});
  REQUIRE(agent.ok());
  return std::move(*agent);
}

bool Eventually(const std::function<bool()>& done, std::chrono::seconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return done();
}

int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

}  // namespace emotion::agent::testing
