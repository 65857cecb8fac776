// A clinic for the portal's benchmarks (portal_load, patient_list): the real session server in
// this process (port 0, SQLite in a temporary folder, the admin made), accounts and sessions made
// over gRPC as a client would, and the real portal in front of it. Errors throw: a benchmark
// that cannot set up has nothing to measure.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "http.h"
#include "portal.h"
#include "server/server.h"
#include "server_fixture.h"
#include "web_client.h"

namespace emotion::testing {

inline void Check(const grpc::Status& s, const std::string& what) {
  if (!s.ok()) throw std::runtime_error(what + ": " + s.error_message());
}

class BenchClinic {
 public:
  // `name` names the temporary folder (with the process id).
  explicit BenchClinic(const std::string& name)
      : dir_(std::filesystem::temp_directory_path() / (name + "." + std::to_string(::getpid()))) {
    std::filesystem::create_directories(dir_);
    server::ServerOptions o;
    o.listen = "127.0.0.1:0";
    o.db_path = dir_ + "/clinic.db";
    o.accounts.password_limits = server::PasswordLimits::Minimum();
    if (!server::CreateAdmin(o.db_path, kAdminName, kPassword, o.accounts.password_limits).ok())
      throw std::runtime_error("create the admin");
    auto started = server::Server::Start(o);
    if (!started.ok()) throw std::runtime_error(started.status().message());
    server_ = std::move(*started);
    channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(server_->port()),
                                   grpc::InsecureChannelCredentials());
    accounts_ = v1::Accounts::NewStub(channel_);
    admin_token_ = Login(kAdminName);
  }
  ~BenchClinic() {
    http_.reset();
    portal_.reset();
    server_.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  BenchClinic(const BenchClinic&) = delete;
  BenchClinic& operator=(const BenchClinic&) = delete;

  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }
  const std::string& admin_token() const { return admin_token_; }
  int http_port() const { return http_->port(); }

  std::string Login(const std::string& name) const {
    v1::LoginRequest req;
    req.set_name(name);
    req.set_password(kPassword);
    v1::LoginResponse resp;
    Check(accounts_->Login(Ctx("").get(), req, &resp), "log in " + name);
    return resp.token();
  }
  // An account made by the admin.
  std::int64_t Register(const std::string& name, v1::Role role) const {
    v1::RegisterRequest req;
    req.set_name(name);
    req.set_password(kPassword);
    req.set_role(role);
    v1::Account made;
    Check(accounts_->Register(Ctx(admin_token_).get(), req, &made), "register " + name);
    return made.id();
  }
  void Assign(std::int64_t therapist, std::int64_t patient) const {
    v1::AssignPatientRequest req;
    req.set_therapist_id(therapist);
    req.set_patient_id(patient);
    v1::AssignPatientResponse out;
    Check(accounts_->AssignPatient(Ctx(admin_token_).get(), req, &out), "assign");
  }
  // A live session of the sun salutation, begun by the patient of `token`.
  v1::Session Start(const std::string& token) const {
    v1::StartSessionRequest req;
    req.set_routine_id("sun-salutation");
    req.set_mode(v1::SESSION_MODE_LIVE);
    v1::Session s;
    Check(v1::Sessions::NewStub(channel_)->StartSession(Ctx(token).get(), req, &s), "start");
    return s;
  }

  // The portal on port 0 in front of the server; `tweak` changes its HTTP options after the
  // portal has set its own (so a baseline may undo one), which Portal::Serve does not allow.
  void StartPortal(const std::function<void(web::HttpOptions&)>& tweak = {}) {
    web::PortalOptions po;
    po.channel = channel_;
    po.server = "127.0.0.1:" + std::to_string(server_->port());
    portal_ = std::make_unique<web::Portal>(po);
    web::HttpOptions h;
    h.listen = "127.0.0.1:0";
    portal_->ConfigureHttp(h);
    if (tweak) tweak(h);
    auto web =
        web::HttpServer::Start(h, [this](const web::Request& r) { return portal_->Handle(r); });
    if (!web.ok()) throw std::runtime_error(web.status().message());
    http_ = std::move(*web);
  }
  // A browser signed in to the portal as `name`.
  WebClient SignIn(const std::string& name) const {
    WebClient b(http_->port());
    const HttpReply form = b.Get("/login");
    const HttpReply in = b.PostForm(
        "/login", {{"csrf", WebClient::Csrf(form.body)}, {"name", name}, {"password", kPassword}});
    if (in.status != 303) throw std::runtime_error("sign-in: " + std::to_string(in.status));
    return b;
  }

 private:
  std::string dir_;
  std::unique_ptr<server::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Accounts::Stub> accounts_;
  std::string admin_token_;
  std::unique_ptr<web::Portal> portal_;
  std::unique_ptr<web::HttpServer> http_;
};

}  // namespace emotion::testing
