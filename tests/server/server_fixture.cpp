#include "server_fixture.h"

#include <catch2/catch.hpp>

#include "emotion/routine.h"
#include "emotion/v1/codec.h"

namespace emotion::testing {

TestServer::TestServer(const std::function<void(server::ServerOptions&)>& tweak) {
  options_.listen = "127.0.0.1:0";
  options_.db_path = db_path();
  options_.accounts.password_limits = server::PasswordLimits::Minimum();
  options_.clock = [this] { return clock_.now.load(); };
  if (tweak) tweak(options_);
  const server::ApiStatus admin = server::CreateAdmin(options_.db_path, kAdminName, kPassword,
                                                      options_.accounts.password_limits);
  REQUIRE(admin.message() == "");
  Start();
  admin_token_ = Login(kAdminName);
}

TestServer::~TestServer() {
  if (server_) server_->Shutdown();
}

void TestServer::Start() {
  auto server = server::Server::Start(options_);
  REQUIRE(server.status().message() == "");
  server_ = std::move(*server);
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  channel_ = grpc::CreateCustomChannel("127.0.0.1:" + std::to_string(server_->port()),
                                       grpc::InsecureChannelCredentials(), args);
}

void TestServer::Restart(const std::function<void(server::ServerOptions&)>& tweak) {
  server_->Shutdown();
  server_.reset();
  options_.listen = "127.0.0.1:0";
  if (tweak) tweak(options_);
  Start();
}

v1::Session TestServer::GetSession(const std::string& token, std::int64_t id) const {
  v1::GetSessionRequest req;
  req.set_session_id(id);
  v1::Session out;
  auto ctx = Ctx(token);
  const grpc::Status s = history()->GetSession(ctx.get(), req, &out);
  INFO("GetSession " << id << ": " << s.error_message());
  REQUIRE(s.ok());
  return out;
}

std::vector<std::uint64_t> TestServer::StoredSequences(const std::string& token,
                                                       std::int64_t id) const {
  std::vector<std::uint64_t> out;
  std::uint64_t after = 0;
  for (;;) {
    v1::GetTakeRequest req;
    req.set_session_id(id);
    req.set_after_sequence(after);
    v1::GetTakeResponse resp;
    auto ctx = Ctx(token);
    const grpc::Status s = history()->GetTake(ctx.get(), req, &resp);
    INFO("GetTake " << id << ": " << s.error_message());
    REQUIRE(s.ok());
    for (const v1::TakeFrame& f : resp.frames()) out.push_back(f.frame().sequence());
    if (resp.next_after_sequence() == 0) return out;
    after = resp.next_after_sequence();
  }
}

std::string TestServer::Login(const std::string& name, const std::string& password) const {
  v1::LoginRequest req;
  req.set_name(name);
  req.set_password(password);
  v1::LoginResponse resp;
  auto ctx = Ctx("");
  const grpc::Status s = accounts()->Login(ctx.get(), req, &resp);
  INFO("login " << name << ": " << s.error_message());
  REQUIRE(s.ok());
  return resp.token();
}

std::int64_t TestServer::CreateAccount(const std::string& name, v1::Role role,
                                       const std::string& creator_token) const {
  v1::RegisterRequest req;
  req.set_name(name);
  req.set_password(kPassword);
  req.set_role(role);
  v1::Account account;
  auto ctx = Ctx(creator_token.empty() ? admin_token_ : creator_token);
  const grpc::Status s = accounts()->Register(ctx.get(), req, &account);
  INFO("register " << name << ": " << s.error_message());
  REQUIRE(s.ok());
  return account.id();
}

void TestServer::Assign(std::int64_t therapist, std::int64_t patient) const {
  v1::AssignPatientRequest req;
  req.set_therapist_id(therapist);
  req.set_patient_id(patient);
  v1::AssignPatientResponse resp;
  auto ctx = Ctx(admin_token_);
  const grpc::Status s = accounts()->AssignPatient(ctx.get(), req, &resp);
  INFO(s.error_message());
  REQUIRE(s.ok());
}

Take TestServer::UploadRoutine(const std::string& token, const std::string& routine_file) const {
  v1::UploadRoutineRequest req;
  req.set_routine_file(routine_file);
  v1::Routine routine;
  auto ctx = Ctx(token);
  const grpc::Status s = routines()->UploadRoutine(ctx.get(), req, &routine);
  INFO(s.error_message());
  REQUIRE(s.ok());
  auto parsed = ParseRoutine(routine_file, routine.id() + ".routine");
  REQUIRE(parsed.ok());
  return MakeExpertTake(*parsed);
}

v1::Session TestServer::StartSession(const std::string& token, v1::SessionMode mode,
                                     std::int64_t source_session_id) const {
  v1::StartSessionRequest req;
  req.set_routine_id("sun-salutation");
  req.set_mode(mode);
  req.set_source_session_id(source_session_id);
  v1::Session session;
  auto ctx = Ctx(token);
  const grpc::Status s = sessions()->StartSession(ctx.get(), req, &session);
  INFO("start session: " << s.error_message());
  REQUIRE(s.ok());
  return session;
}

std::unique_ptr<grpc::ClientContext> Ctx(const std::string& token, int deadline_s) {
  auto ctx = std::make_unique<grpc::ClientContext>();
  if (!token.empty()) ctx->AddMetadata("authorization", "Bearer " + token);
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(deadline_s));
  return ctx;
}

v1::PoseFrame WireFrame(std::uint64_t sequence, const Frame& frame) {
  v1::PoseFrame f;
  v1::ToProto(sequence, frame, &f);
  return f;
}

v1::PoseFrame IdentityFrame(std::uint64_t sequence, double time_s) {
  v1::PoseFrame f;
  f.set_sequence(sequence);
  f.set_sensor_time_s(time_s);
  for (int i = 0; i < 10; ++i) f.add_segments()->set_w(1.0f);
  return f;
}

}  // namespace emotion::testing
