// ExportCalls (export_calls.h) with real gRPC calls: a History service whose ExportTakeStream
// holds its call in ExportCalls as a long export does, writing a piece every few milliseconds or
// (format "stall") one piece and then nothing, as an export whose client stopped reading does;
// the stream guard on a real store, and real log-ins. (The real exports of the test takes are
// written whole into gRPC's buffers at once, so only such a service holds calls open.)
#include "server/rpc/export_calls.h"

#include <grpcpp/grpcpp.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <thread>

#include "emotion/v1/history.grpc.pb.h"
#include "server/rpc/access.h"
#include "server/rpc/grpc_status.h"
#include "server/rpc/stream_guard.h"
#include "store_rig.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

class HeldExports final : public v1::History::Service {
 public:
  HeldExports(server::Store& store, server::StreamGuard& guard, server::ExportCalls::Options o)
      : calls(o, guard), store_(store) {}
  grpc::Status ExportTakeStream(grpc::ServerContext* ctx, const v1::ExportTakeRequest* req,
                                grpc::ServerWriter<v1::ExportTakeChunk>* writer) override {
    auto caller = server::Authenticate(store_, *ctx);
    if (!caller.ok()) return server::ToGrpcStatus(caller.status());
    auto call = calls.Begin(
        *ctx, server::StreamGrant{caller->token_hash, caller->id(), caller->role(), caller->id()});
    if (!call.ok()) return server::ToGrpcStatus(call.status());
    v1::ExportTakeChunk chunk;
    chunk.set_data("a piece");
    bool more = writer->Write(chunk);
    (*call)->Progress();
    while (more && !ctx->IsCancelled()) {
      std::this_thread::sleep_for(10ms);
      if (req->format() != "stall") {
        more = writer->Write(chunk);
        (*call)->Progress();
      }
    }
    return server::ToGrpcStatus((*call)->why());
  }
  server::ExportCalls calls;

 private:
  server::Store& store_;
};

struct Rig {
  explicit Rig(server::ExportCalls::Options o)
      : store("exports.db"), guard(*store.store, 50ms, 16) {
    guard.Start();
    service = std::make_unique<HeldExports>(*store.store, guard, o);
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    builder.RegisterService(service.get());
    server = builder.BuildAndStart();
    REQUIRE(port > 0);
    channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                  grpc::InsecureChannelCredentials());
  }
  ~Rig() {
    server->Shutdown(std::chrono::system_clock::now() + 2s);
    guard.Stop();
  }
  std::string LogIn(const std::string& name) {
    if (!store.store->accounts().GetAccountByName(name).ok()) {
      REQUIRE(store.store->accounts()
                  .CreateAccount(name, "password123", server::Role::kPlayer, "")
                  .ok());
    }
    auto login = store.store->accounts().LogIn(name, "password123");
    REQUIRE(login.ok());
    return login->token;
  }
  StoreRig store;
  server::StreamGuard guard;
  std::unique_ptr<HeldExports> service;
  std::unique_ptr<grpc::Server> server;
  int port = 0;
  std::shared_ptr<grpc::Channel> channel;
};

// One export call, from its first piece (or its refusal) to its end.
struct Export {
  Export(Rig& rig, const std::string& token, const std::string& format = "steady")
      : stub(v1::History::NewStub(rig.channel)) {
    ctx.AddMetadata("authorization", "Bearer " + token);
    ctx.set_deadline(std::chrono::system_clock::now() + 20s);
    v1::ExportTakeRequest req;
    req.set_format(format);
    reader = stub->ExportTakeStream(&ctx, req);
    running = reader->Read(&chunk);
  }
  grpc::Status End() {
    while (reader->Read(&chunk)) {
    }
    return reader->Finish();
  }
  void Cancel() { ctx.TryCancel(); }
  std::unique_ptr<v1::History::Stub> stub;
  grpc::ClientContext ctx;
  std::unique_ptr<grpc::ClientReader<v1::ExportTakeChunk>> reader;
  v1::ExportTakeChunk chunk;
  bool running = false;
};

bool Eventually(const std::function<bool()>& done) {
  for (int i = 0; i < 200; ++i) {
    if (done()) return true;
    std::this_thread::sleep_for(25ms);
  }
  return false;
}

}  // namespace

TEST_CASE("exports: two at once an account, a few in all, and room again when one ends") {
  Rig rig({.max_running = 3, .max_per_account = 2, .stall_timeout = 30s});
  const std::string pat = rig.LogIn("pat"), ther = rig.LogIn("ther"), uma = rig.LogIn("uma");
  Export one(rig, pat), two(rig, pat);
  REQUIRE(one.running);
  REQUIRE(two.running);
  Export three(rig, pat);
  const grpc::Status refused = three.End();
  CHECK(refused.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED);
  CHECK(refused.error_message().find("the most one account may") != std::string::npos);
  // Another account is not kept out by pat's, up to the server's own limit.
  Export theirs(rig, ther);
  CHECK(theirs.running);
  Export full(rig, uma);
  const grpc::Status server_full = full.End();
  CHECK(server_full.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED);
  CHECK(server_full.error_message().find("exports are running") != std::string::npos);
  // One ends: pat may start another.
  one.Cancel();
  (void)one.End();
  REQUIRE(Eventually([&] { return rig.service->calls.running() == 2; }));
  Export again(rig, pat);
  CHECK(again.running);
  for (Export* e : {&two, &theirs, &again}) {
    e->Cancel();
    (void)e->End();
  }
  CHECK(Eventually([&] { return rig.service->calls.running() == 0; }));
}

TEST_CASE(
    "exports: one whose client takes nothing is ended after the stall timeout, a steady one runs "
    "on") {
  Rig rig({.max_running = 8, .max_per_account = 2, .stall_timeout = 400ms});
  const std::string pat = rig.LogIn("pat");
  const auto start = Clock::now();
  Export stalled(rig, pat, "stall"), steady(rig, pat);
  REQUIRE(stalled.running);
  REQUIRE(steady.running);
  const grpc::Status ended = stalled.End();
  const double after_s = std::chrono::duration<double>(Clock::now() - start).count();
  CAPTURE(ended.error_message(), after_s);
  CHECK_FALSE(ended.ok());
  CHECK(after_s >= 0.35);
  CHECK(after_s < 2.0);
  // The steady one is still running, well past the timeout.
  std::this_thread::sleep_for(600ms);
  CHECK(rig.service->calls.running() == 1);
  CHECK(steady.reader->Read(&steady.chunk));
  steady.Cancel();
  (void)steady.End();
}

TEST_CASE("exports: a log-out ends the exports of that log-in within a second, and no other") {
  Rig rig({.max_running = 8, .max_per_account = 2, .stall_timeout = 30s});
  const std::string first = rig.LogIn("pat"), second = rig.LogIn("pat");
  Export out(rig, first), kept(rig, second);
  REQUIRE(out.running);
  REQUIRE(kept.running);
  auto who = rig.store.store->accounts().Authenticate(first);
  REQUIRE(who.ok());
  const auto at = Clock::now();
  REQUIRE(rig.store.store->accounts().LogOut(*who).ok());
  const grpc::Status ended = out.End();
  CHECK_FALSE(ended.ok());
  CHECK(std::chrono::duration<double>(Clock::now() - at).count() < 1.0);
  CHECK(kept.reader->Read(&kept.chunk));
  kept.Cancel();
  (void)kept.End();
}

}  // namespace emotion::testing
