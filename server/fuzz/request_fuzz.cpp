// libFuzzer target: arbitrary bytes as the request of any unary RPC, handed to the real services
// over a real database by an admin, a therapist or a player, and as an agent's pose frame through
// the frame checks into a live sun salutation; and, as the agent reads it from the server, an
// ingest stream's status details (emotion/v1/refusal.h). No request may crash the server, and
// none may end in INTERNAL or UNKNOWN: those are for a failing disk, and this one is healthy.
// Build with -DEMOTION_FUZZ=ON (clang); docs/development.md, "Fuzzing".
//
// Input: byte 0 picks the caller, byte 1 the method; the rest is the serialized request. Logout
// and ChangePassword are left out: they would end the callers' log-ins for every later input.
// The database starts afresh every kResetEvery inputs, so uploads do not pile up without end.
#include <grpcpp/test/server_context_test_spouse.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "emotion/v1/codec.h"
#include "emotion/v1/mutex_checks.h"
#include "emotion/v1/refusal.h"
#include "server/live/ingest_writer.h"
#include "server/live/live_session.h"
#include "server/live/routine_cache.h"
#include "server/live/session_hub.h"
#include "server/rpc/proto_convert.h"
#include "server/rpc/services.h"
#include "server/rpc/stream_codec.h"
#include "server/store/store.h"

namespace emotion::server {
namespace {

constexpr int kResetEvery = 20000;
constexpr int kMethods = 27;  // the cases below
constexpr const char* kPassword = "fuzzing password";

// One server's worth of services, wired as Server::Start wires them, without the network.
struct Services {
  explicit Services(const std::string& dir) {
    Store::Options store_options;
    store_options.path = dir + "/emotion.db";
    store_options.database.synchronous_full = false;  // a fuzzer's database needs no fsync
    store_options.accounts.password_limits = PasswordLimits::Minimum();
    auto opened = Store::Open(store_options);
    if (!opened.ok()) Die("open: " + opened.status().message());
    store = std::move(*opened);
    routines = std::make_unique<RoutineCache>(*store);
    hub = std::make_unique<SessionHub>(*store, *routines, SessionHub::Options{});
    IngestWriter::Options writer_options;
    writer_options.path = store_options.path;
    writer_options.database.synchronous_full = false;
    auto started = IngestWriter::Start(
        writer_options, [this](std::int64_t id, std::uint64_t seq) { hub->OnDurable(id, seq); });
    if (!started.ok()) Die("writer: " + started.status().message());
    writer = std::move(*started);
    hub->Start(writer.get());
    guard = std::make_unique<StreamGuard>(*store, std::chrono::milliseconds(250), 16);
    ServiceOptions options;
    options.allow_self_registration = true;
    options.max_expert_take_bytes = 256 << 10;  // so uploads stay small
    accounts = std::make_unique<AccountsService>(*store, options);
    routine_service = std::make_unique<RoutinesService>(*store, *routines, options);
    sessions = std::make_unique<SessionsService>(*store, *hub, *routines, *guard, options,
                                                 SessionHub::Options{});
    history = std::make_unique<HistoryService>(*store, *guard);
    programmes = std::make_unique<ProgrammesService>(*store);

    const std::int64_t patient = Account("pat", Role::kPlayer);
    const std::int64_t therapist = Account("ther", Role::kTherapist);
    Account("admin", Role::kAdmin);
    if (!store->accounts().SetAssignment(therapist, patient, true).ok()) Die("assign");
    for (const char* name : {"admin", "ther", "pat"}) {
      auto login = store->accounts().LogIn(name, kPassword);
      if (!login.ok()) Die("log-in: " + login.status().message());
      tokens.push_back(login->token);
    }
    // A session with frames, so history and playback requests find something.
    auto session = store->sessions().CreateSession({.patient_id = patient,
                                                    .routine_id = "sun-salutation",
                                                    .mode = SessionMode::kLive,
                                                    .started_by = patient});
    if (!session.ok()) Die("session: " + session.status().message());
    live_session = session->id;
  }
  ~Services() {
    sessions->Stop();
    hub->Shutdown();
    guard->Stop();
    writer->Stop();
  }

  std::int64_t Account(const std::string& name, Role role) {
    auto a = store->accounts().CreateAccount(name, kPassword, role, name);
    if (!a.ok()) Die("account: " + a.status().message());
    return a->id;
  }
  [[noreturn]] static void Die(const std::string& what) {
    std::fprintf(stderr, "request_fuzz: %s\n", what.c_str());
    std::abort();
  }

  std::unique_ptr<Store> store;
  std::unique_ptr<RoutineCache> routines;
  std::unique_ptr<SessionHub> hub;
  std::unique_ptr<IngestWriter> writer;
  std::unique_ptr<StreamGuard> guard;
  std::unique_ptr<AccountsService> accounts;
  std::unique_ptr<RoutinesService> routine_service;
  std::unique_ptr<SessionsService> sessions;
  std::unique_ptr<HistoryService> history;
  std::unique_ptr<ProgrammesService> programmes;
  std::vector<std::string> tokens;  // admin, therapist, player
  std::int64_t live_session = 0;
};

// Parses the request and calls the handler as `token`'s holder would over gRPC.
template <typename Service, typename Request, typename Response>
grpc::Status Call(Service& service,
                  grpc::Status (Service::*method)(grpc::ServerContext*, const Request*, Response*),
                  const std::string& token, std::string_view bytes) {
  Request request;
  if (!request.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) return grpc::Status();
  grpc::ServerContext context;
  grpc::testing::ServerContextTestSpouse spouse(&context);
  if (!token.empty()) spouse.AddClientMetadata("authorization", "Bearer " + token);
  Response response;
  return (service.*method)(&context, &request, &response);
}

// A frame as an agent sends it, through the checks and a live session's coach.
void IngestFrame(Services& s, std::string_view bytes) {
  v1::IngestMessage message;
  if (!message.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) return;
  if (message.has_sensors()) {
    (void)v1::SensorReportFromProto(message.sensors());
    (void)v1::SensorReportForDisplay(message.sensors());
    return;
  }
  std::vector<IncomingFrame> frames;
  (void)DecodeFrames(message, &frames);  // the frames before a bad one are taken
  static std::unique_ptr<LiveSession> live;
  static std::uint64_t fed = 0;
  if (!live || ++fed % 5000 == 0) {
    auto record = s.store->sessions().GetSession(s.live_session);
    auto routine = s.routines->Get("sun-salutation");
    if (!record.ok() || !routine.ok()) Services::Die("the live session's records");
    auto created = LiveSession::Create(*record, (*routine)->routine, (*routine)->expert);
    if (!created.ok()) Services::Die("live session: " + created.status().message());
    live = std::move(*created);
  }
  for (IncomingFrame& f : frames) (void)live->Accept(f.sequence, f.frame);
}

// Whatever a stream's details hold, the frame they name (if any) is at least 1, and naming it
// again reads back the same.
void RefusalDetails(std::string_view bytes) {
  const grpc::Status st(grpc::StatusCode::INVALID_ARGUMENT, "refused", std::string(bytes));
  const std::optional<std::uint64_t> refused = v1::RefusedFrame(st);
  if (!refused) return;
  if (*refused == 0 || v1::RefusedFrame(v1::WithRefusedFrame(st, *refused)) != refused) {
    Services::Die("the refusal detail's frame does not read back");
  }
}

}  // namespace
}  // namespace emotion::server

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  emotion::v1::DisableMutexDeadlockDetection();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace emotion::server;
  namespace v1 = emotion::v1;
  static std::string dir;
  static std::unique_ptr<Services> services;
  static int calls = 0;
  if (!services || ++calls % kResetEvery == 0) {
    services.reset();
    if (!dir.empty()) std::filesystem::remove_all(dir);
    char pattern[] = "/tmp/request_fuzz.XXXXXX";
    if (mkdtemp(pattern) == nullptr) Services::Die("mkdtemp");
    dir = pattern;
    services = std::make_unique<Services>(dir);
  }
  if (size < 2) return 0;
  Services& s = *services;
  const std::uint8_t who = data[0] % 4;  // 3: no token at all
  const std::string token = who < 3 ? s.tokens[who] : std::string();
  const std::string_view bytes(reinterpret_cast<const char*>(data + 2), size - 2);

  auto& a = *s.accounts;
  auto& r = *s.routine_service;
  auto& q = *s.sessions;
  auto& h = *s.history;
  auto& p = *s.programmes;
  grpc::Status status;
  switch (data[1] % kMethods) {
    case 0:
      status = Call(a, &AccountsService::Register, token, bytes);
      break;
    case 1:
      status = Call(a, &AccountsService::Login, token, bytes);
      break;
    case 2:
      status = Call(a, &AccountsService::WhoAmI, token, bytes);
      break;
    case 3:
      status = Call(a, &AccountsService::ListAccounts, token, bytes);
      break;
    case 4:
      status = Call(a, &AccountsService::AssignPatient, token, bytes);
      break;
    case 5:
      status = Call(a, &AccountsService::UnassignPatient, token, bytes);
      break;
    case 6:
      status = Call(r, &RoutinesService::ListRoutines, token, bytes);
      break;
    case 7:
      status = Call(r, &RoutinesService::GetRoutine, token, bytes);
      break;
    case 8:
      status = Call(r, &RoutinesService::UploadRoutine, token, bytes);
      break;
    case 9:
      status = Call(r, &RoutinesService::AssignRoutine, token, bytes);
      break;
    case 10:
      status = Call(q, &SessionsService::StartSession, token, bytes);
      break;
    case 11:
      status = Call(q, &SessionsService::GetCurrentSession, token, bytes);
      break;
    case 12:
      status = Call(q, &SessionsService::EndSession, token, bytes);
      break;
    case 13:
      status = Call(q, &SessionsService::RequestCalibration, token, bytes);
      break;
    case 14:
      status = Call(h, &HistoryService::ListSessions, token, bytes);
      break;
    case 15:
      status = Call(h, &HistoryService::GetSession, token, bytes);
      break;
    case 16:
      status = Call(h, &HistoryService::GetTake, token, bytes);
      break;
    case 17:
      status = Call(h, &HistoryService::GetFeedback, token, bytes);
      break;
    case 18:
      status = Call(h, &HistoryService::ExportTake, token, bytes);
      break;
    case 19:
      status = Call(h, &HistoryService::GetProgress, token, bytes);
      break;
    case 20:
      IngestFrame(s, bytes);
      break;
    case 21:
      RefusalDetails(bytes);
      break;
    case 22:
      status = Call(p, &ProgrammesService::Prescribe, token, bytes);
      break;
    case 23:
      status = Call(p, &ProgrammesService::GetProgramme, token, bytes);
      break;
    case 24:
      status = Call(p, &ProgrammesService::ListPrescriptions, token, bytes);
      break;
    case 25:
      status = Call(p, &ProgrammesService::RateSession, token, bytes);
      break;
    case 26:
      status = Call(p, &ProgrammesService::ListPatientOverviews, token, bytes);
      break;
  }
  if (status.error_code() == grpc::StatusCode::INTERNAL ||
      status.error_code() == grpc::StatusCode::UNKNOWN) {
    Services::Die("method " + std::to_string(data[1] % kMethods) + " answered " +
                  std::to_string(status.error_code()) + ": " + status.error_message());
  }
  return 0;
}
