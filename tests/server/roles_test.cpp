// The permission matrix (docs/server.md): every RPC called by the patient, another player, the
// patient's therapist, another therapist, an admin and a caller without a token, on the patient's
// data. Table-driven: one row per RPC, one expected status code per caller.
#include <array>
#include <catch2/catch.hpp>
#include <functional>
#include <map>

#include "emotion/routine.h"
#include "emotion/v1/programme.grpc.pb.h"
#include "server_fixture.h"

namespace emotion::testing {
namespace {

using grpc::StatusCode;
using namespace std::chrono_literals;

enum Who { kPatient, kOtherPlayer, kTherapist, kOtherTherapist, kAdmin, kNoToken, kWhoCount };
const char* kWhoNames[] = {"patient",         "other player", "therapist of patient",
                           "other therapist", "admin",        "no token"};

constexpr StatusCode OK = StatusCode::OK;
constexpr StatusCode PD = StatusCode::PERMISSION_DENIED;
constexpr StatusCode UA = StatusCode::UNAUTHENTICATED;
constexpr StatusCode NF = StatusCode::NOT_FOUND;

struct World {
  TestServer server;
  std::int64_t patient = 0, other_player = 0, therapist = 0, other_therapist = 0;
  std::array<std::string, kWhoCount> tokens;
  int counter = 0;

  World() {
    patient = server.CreateAccount("pat", v1::ROLE_PLAYER);
    other_player = server.CreateAccount("quinn", v1::ROLE_PLAYER);
    therapist = server.CreateAccount("ther", v1::ROLE_THERAPIST);
    other_therapist = server.CreateAccount("uma", v1::ROLE_THERAPIST);
    server.Assign(therapist, patient);
    server.Assign(other_therapist, other_player);
    tokens = {server.Login("pat"), server.Login("quinn"), server.Login("ther"),
              server.Login("uma"), server.admin_token(),  ""};
  }

  // A fresh live session of the patient, started by the admin.
  std::int64_t NewSession() {
    v1::StartSessionRequest req;
    req.set_routine_id("sun-salutation");
    req.set_mode(v1::SESSION_MODE_LIVE);
    req.set_patient_id(patient);
    v1::Session s;
    auto ctx = Ctx(server.admin_token());
    REQUIRE(server.sessions()->StartSession(ctx.get(), req, &s).ok());
    return s.id();
  }
  // A fresh live session of the patient that is over (ended early), so it may be rated.
  std::int64_t EndedSession() {
    v1::EndSessionRequest req;
    req.set_session_id(NewSession());
    v1::Session s;
    auto ctx = Ctx(server.admin_token());
    REQUIRE(server.sessions()->EndSession(ctx.get(), req, &s).ok());
    return s.id();
  }
};

struct Row {
  const char* rpc;
  std::array<StatusCode, kWhoCount> expected;
  std::function<StatusCode(World&, Who, const std::string& token)> call;
};

template <typename Stub, typename Req, typename Resp>
StatusCode Unary(grpc::Status (Stub::*method)(grpc::ClientContext*, const Req&, Resp*), Stub& stub,
                 const std::string& token, const Req& req) {
  Resp resp;
  auto ctx = Ctx(token);
  return (stub.*method)(ctx.get(), req, &resp).error_code();
}

std::vector<Row> Rows() {
  using A = v1::Accounts::Stub;
  using R = v1::Routines::Stub;
  using S = v1::Sessions::Stub;
  using H = v1::History::Stub;
  std::vector<Row> rows;
  //                                     patient other   ther   o.ther admin  none
  rows.push_back({"Register", {PD, PD, OK, OK, OK, UA}, [](World& w, Who, const std::string& t) {
                    v1::RegisterRequest req;
                    req.set_name("new" + std::to_string(++w.counter));
                    req.set_password(kPassword);
                    req.set_role(v1::ROLE_PLAYER);
                    return Unary(&A::Register, *w.server.accounts(), t, req);
                  }});
  rows.push_back({"WhoAmI", {OK, OK, OK, OK, OK, UA}, [](World& w, Who, const std::string& t) {
                    return Unary(&A::WhoAmI, *w.server.accounts(), t, v1::WhoAmIRequest());
                  }});
  rows.push_back(
      {"ListAccounts", {PD, PD, OK, OK, OK, UA}, [](World& w, Who, const std::string& t) {
         return Unary(&A::ListAccounts, *w.server.accounts(), t, v1::ListAccountsRequest());
       }});
  rows.push_back(
      {"AssignPatient", {PD, PD, PD, PD, OK, UA}, [](World& w, Who, const std::string& t) {
         v1::AssignPatientRequest req;
         req.set_therapist_id(w.therapist);
         req.set_patient_id(w.patient);
         return Unary(&A::AssignPatient, *w.server.accounts(), t, req);
       }});
  rows.push_back(
      {"UnassignPatient", {PD, PD, PD, PD, OK, UA}, [](World& w, Who, const std::string& t) {
         v1::AssignPatientRequest req;
         req.set_therapist_id(w.other_therapist);
         req.set_patient_id(w.patient);
         return Unary(&A::UnassignPatient, *w.server.accounts(), t, req);
       }});
  rows.push_back(
      {"ListRoutines", {OK, PD, OK, PD, OK, UA}, [](World& w, Who, const std::string& t) {
         v1::ListRoutinesRequest req;
         req.set_patient_id(w.patient);
         return Unary(&R::ListRoutines, *w.server.routines(), t, req);
       }});
  rows.push_back({"GetRoutine", {OK, OK, OK, OK, OK, UA}, [](World& w, Who, const std::string& t) {
                    v1::GetRoutineRequest req;
                    req.set_id("sun-salutation");
                    return Unary(&R::GetRoutine, *w.server.routines(), t, req);
                  }});
  rows.push_back(
      {"UploadRoutine", {PD, PD, OK, OK, OK, UA}, [](World& w, Who, const std::string& t) {
         std::string text(BuiltinRoutineText("sun-salutation"));
         const std::string id = "routine sun-salutation";
         text.replace(text.find(id), id.size(), "routine upload" + std::to_string(++w.counter));
         v1::UploadRoutineRequest req;
         req.set_routine_file(text);
         return Unary(&R::UploadRoutine, *w.server.routines(), t, req);
       }});
  rows.push_back(
      {"AssignRoutine", {PD, PD, OK, PD, OK, UA}, [](World& w, Who, const std::string& t) {
         v1::AssignRoutineRequest req;
         req.set_patient_id(w.patient);
         req.set_routine_id("sun-salutation");
         return Unary(&R::AssignRoutine, *w.server.routines(), t, req);
       }});
  rows.push_back(
      {"StartSession", {OK, PD, OK, PD, OK, UA}, [](World& w, Who who, const std::string& t) {
         v1::StartSessionRequest req;
         req.set_routine_id("sun-salutation");
         req.set_mode(v1::SESSION_MODE_LIVE);
         req.set_patient_id(who == kPatient ? 0 : w.patient);
         return Unary(&S::StartSession, *w.server.sessions(), t, req);
       }});
  rows.push_back(
      {"GetCurrentSession", {OK, PD, OK, PD, OK, UA}, [](World& w, Who who, const std::string& t) {
         w.NewSession();
         v1::GetCurrentSessionRequest req;
         req.set_patient_id(who == kPatient ? 0 : w.patient);
         return Unary(&S::GetCurrentSession, *w.server.sessions(), t, req);
       }});
  rows.push_back({"EndSession", {OK, NF, OK, NF, OK, UA}, [](World& w, Who, const std::string& t) {
                    v1::EndSessionRequest req;
                    req.set_session_id(w.NewSession());
                    return Unary(&S::EndSession, *w.server.sessions(), t, req);
                  }});
  rows.push_back(
      {"RequestCalibration", {OK, NF, OK, NF, OK, UA}, [](World& w, Who, const std::string& t) {
         v1::CalibrationRequest req;
         req.set_session_id(w.NewSession());
         req.set_kind(v1::CALIBRATION_KIND_FULL_RESET);
         return Unary(&S::RequestCalibration, *w.server.sessions(), t, req);
       }});
  // Frames come only from the patient's own agent.
  rows.push_back({"Ingest", {OK, NF, PD, NF, PD, UA}, [](World& w, Who, const std::string& t) {
                    const std::int64_t id = w.NewSession();
                    auto ctx = Ctx(t);
                    auto stub = w.server.sessions();
                    auto stream = stub->Ingest(ctx.get());
                    v1::IngestMessage hello;
                    hello.mutable_hello()->set_session_id(id);
                    stream->Write(hello);
                    v1::IngestReply reply;
                    const bool ready = stream->Read(&reply) && reply.has_ready();
                    stream->WritesDone();
                    while (stream->Read(&reply)) {
                    }
                    const grpc::Status s = stream->Finish();
                    return ready && s.ok() ? OK : s.error_code();
                  }});
  rows.push_back({"Watch", {OK, NF, OK, NF, OK, UA}, [](World& w, Who, const std::string& t) {
                    v1::WatchRequest req;
                    req.set_session_id(w.NewSession());
                    auto ctx = Ctx(t);
                    auto stub = w.server.sessions();
                    auto reader = stub->Watch(ctx.get(), req);
                    v1::WatchEvent event;
                    if (reader->Read(&event) && event.has_session()) {
                      ctx->TryCancel();
                      while (reader->Read(&event)) {
                      }
                      (void)reader->Finish();
                      return OK;
                    }
                    return reader->Finish().error_code();
                  }});
  rows.push_back(
      {"ListSessions", {OK, PD, OK, PD, OK, UA}, [](World& w, Who who, const std::string& t) {
         v1::ListSessionsRequest req;
         req.set_patient_id(who == kPatient ? 0 : w.patient);
         return Unary(&H::ListSessions, *w.server.history(), t, req);
       }});
  rows.push_back({"GetSession", {OK, NF, OK, NF, OK, UA}, [](World& w, Who, const std::string& t) {
                    v1::GetSessionRequest req;
                    req.set_session_id(w.NewSession());
                    return Unary(&H::GetSession, *w.server.history(), t, req);
                  }});
  rows.push_back({"GetTake", {OK, NF, OK, NF, OK, UA}, [](World& w, Who, const std::string& t) {
                    v1::GetTakeRequest req;
                    req.set_session_id(w.NewSession());
                    return Unary(&H::GetTake, *w.server.history(), t, req);
                  }});
  // An unfinished session has no feedback: those allowed to look learn that (NOT_FOUND).
  rows.push_back({"GetFeedback", {NF, NF, NF, NF, NF, UA}, [](World& w, Who, const std::string& t) {
                    v1::GetSessionRequest req;
                    req.set_session_id(w.NewSession());
                    return Unary(&H::GetFeedback, *w.server.history(), t, req);
                  }});
  rows.push_back(
      {"GetProgress", {OK, PD, OK, PD, OK, UA}, [](World& w, Who who, const std::string& t) {
         v1::GetProgressRequest req;
         req.set_patient_id(who == kPatient ? 0 : w.patient);
         return Unary(&H::GetProgress, *w.server.history(), t, req);
       }});
  rows.push_back({"ExportTake", {OK, NF, OK, NF, OK, UA}, [](World& w, Who, const std::string& t) {
                    v1::ExportTakeRequest req;
                    req.set_session_id(w.NewSession());
                    req.set_format("csv");
                    return Unary(&H::ExportTake, *w.server.history(), t, req);
                  }});
  rows.push_back(
      {"ExportTakeStream", {OK, NF, OK, NF, OK, UA}, [](World& w, Who, const std::string& t) {
         v1::ExportTakeRequest req;
         req.set_session_id(w.NewSession());
         req.set_format("csv");
         auto ctx = Ctx(t);
         auto stub = w.server.history();
         auto reader = stub->ExportTakeStream(ctx.get(), req);
         v1::ExportTakeChunk chunk;
         while (reader->Read(&chunk)) {
         }
         return reader->Finish().error_code();
       }});
  // Anyone may log in; log-out and password change act on the caller's own account (a fresh
  // log-in, so the tokens above stay valid).
  rows.push_back({"Login", {OK, OK, OK, OK, OK, OK}, [](World& w, Who who, const std::string&) {
                    const char* names[] = {"pat", "quinn", "ther", "uma", kAdminName, "pat"};
                    v1::LoginRequest req;
                    req.set_name(names[who]);
                    req.set_password(kPassword);
                    return Unary(&A::Login, *w.server.accounts(), "", req);
                  }});
  rows.push_back({"Logout", {OK, OK, OK, OK, OK, UA}, [](World& w, Who who, const std::string&) {
                    const char* names[] = {"pat", "quinn", "ther", "uma", kAdminName};
                    const std::string token = who == kNoToken ? "" : w.server.Login(names[who]);
                    return Unary(&A::Logout, *w.server.accounts(), token, v1::LogoutRequest());
                  }});
  rows.push_back(
      {"ChangePassword", {OK, OK, OK, OK, OK, UA}, [](World& w, Who who, const std::string&) {
         const char* names[] = {"pat", "quinn", "ther", "uma", kAdminName};
         const std::string token = who == kNoToken ? "" : w.server.Login(names[who]);
         v1::ChangePasswordRequest req;
         req.set_old_password(kPassword);
         req.set_new_password(kPassword);
         return Unary(&A::ChangePassword, *w.server.accounts(), token, req);
       }});
  return rows;
}

// The home programme's calls (docs/programme.md), on the patient's programme.
void AddProgrammeRows(std::vector<Row>& rows) {
  using P = v1::Programmes::Stub;
  //                                     patient other   ther   o.ther admin  none
  rows.push_back({"Prescribe", {PD, PD, OK, PD, OK, UA}, [](World& w, Who, const std::string& t) {
                    v1::PrescribeRequest req;
                    req.set_patient_id(w.patient);
                    v1::Prescription* p = req.mutable_prescription();
                    p->add_routines()->set_routine_id("sun-salutation");
                    p->mutable_routines(0)->set_tolerance_deg(20);
                    p->set_times_per_week(3);
                    p->set_from("2027-01-04");
                    p->set_until("2027-03-28");
                    return Unary(&P::Prescribe, *w.server.programmes(), t, req);
                  }});
  rows.push_back(
      {"GetProgramme", {OK, PD, OK, PD, OK, UA}, [](World& w, Who, const std::string& t) {
         v1::GetProgrammeRequest req;
         req.set_patient_id(w.patient);
         return Unary(&P::GetProgramme, *w.server.programmes(), t, req);
       }});
  rows.push_back(
      {"ListPrescriptions", {OK, PD, OK, PD, OK, UA}, [](World& w, Who, const std::string& t) {
         v1::ListPrescriptionsRequest req;
         req.set_patient_id(w.patient);
         return Unary(&P::ListPrescriptions, *w.server.programmes(), t, req);
       }});
  rows.push_back(
      {"ListPatientOverviews", {PD, PD, OK, PD, OK, UA}, [](World& w, Who, const std::string& t) {
         v1::ListPatientOverviewsRequest req;
         req.add_patient_ids(w.patient);
         return Unary(&P::ListPatientOverviews, *w.server.programmes(), t, req);
       }});
  rows.push_back({"RateSession", {OK, NF, OK, NF, OK, UA}, [](World& w, Who, const std::string& t) {
                    v1::RateSessionRequest req;
                    req.set_session_id(w.EndedSession());
                    req.set_exertion(4);
                    req.set_pain(1);
                    return Unary(&P::RateSession, *w.server.programmes(), t, req);
                  }});
}

TEST_CASE("roles: every RPC for patient and other player and therapists and admin and no token") {
  World world;
  // The programme's rows first: the last rows (ChangePassword) end every session's tokens.
  std::vector<Row> rows;
  AddProgrammeRows(rows);
  for (Row& row : Rows()) rows.push_back(std::move(row));
  // Every RPC of every service is in the table.
  std::size_t methods = 0;
  for (const char* service : {"emotion.v1.Accounts", "emotion.v1.Routines", "emotion.v1.Sessions",
                              "emotion.v1.History", "emotion.v1.Programmes"}) {
    methods += google::protobuf::DescriptorPool::generated_pool()
                   ->FindServiceByName(service)
                   ->method_count();
  }
  CHECK(rows.size() == methods);
  for (const Row& row : rows) {
    for (int who = 0; who < kWhoCount; ++who) {
      INFO(row.rpc << " by " << kWhoNames[who]);
      const StatusCode got = row.call(world, static_cast<Who>(who), world.tokens[who]);
      CHECK(got == row.expected[who]);
    }
  }
}

TEST_CASE("roles: a token is refused after logout and after expiry and when malformed") {
  TestServer server([](server::ServerOptions& o) { o.accounts.token_ttl_s = 60; });
  server.CreateAccount("pat", v1::ROLE_PLAYER);
  const std::string token = server.Login("pat");
  auto who = [&](const std::string& t) {
    return Unary(&v1::Accounts::Stub::WhoAmI, *server.accounts(), t, v1::WhoAmIRequest());
  };
  CHECK(who(token) == OK);
  CHECK(who("not-a-token") == UA);
  server.clock().now += 61;
  CHECK(who(token) == UA);
  const std::string second = server.Login("pat");
  CHECK(who(second) == OK);
  CHECK(Unary(&v1::Accounts::Stub::Logout, *server.accounts(), second, v1::LogoutRequest()) == OK);
  CHECK(who(second) == UA);
  // Metadata that is not "Bearer <token>".
  grpc::ClientContext ctx;
  ctx.AddMetadata("authorization", "Basic abc");
  v1::Account account;
  CHECK(server.accounts()->WhoAmI(&ctx, v1::WhoAmIRequest(), &account).error_code() == UA);
}

}  // namespace
}  // namespace emotion::testing
