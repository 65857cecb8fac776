// UploadRoutine's check_only (the portal's routine editor checks a routine before it is saved):
// the same checks as an upload, with the same answers, and nothing stored.
#include <catch2/catch.hpp>

#include "emotion/routine.h"
#include "emotion/take_file.h"
#include "server_fixture.h"

namespace emotion::testing {
namespace {

using grpc::StatusCode;

std::string RoutineWithId(const std::string& id) {
  std::string text(BuiltinRoutineText("sun-salutation"));
  const std::string old = "routine sun-salutation";
  text.replace(text.find(old), old.size(), "routine " + id);
  return text;
}

TEST_CASE("routine check: a check stores nothing and answers as the upload would") {
  TestServer server;
  server.CreateAccount("ther", v1::ROLE_THERAPIST);
  const std::string token = server.Login("ther");
  auto routines = server.routines();
  auto upload = [&](const std::string& text, bool check_only, v1::Routine* out) {
    v1::UploadRoutineRequest req;
    req.set_routine_file(text);
    req.set_check_only(check_only);
    auto ctx = Ctx(token);
    return routines->UploadRoutine(ctx.get(), req, out);
  };
  auto stored = [&](const std::string& id) {
    v1::GetRoutineRequest req;
    req.set_id(id);
    v1::Routine r;
    auto ctx = Ctx(token);
    return routines->GetRoutine(ctx.get(), req, &r).error_code();
  };

  v1::Routine checked;
  grpc::Status s = upload(RoutineWithId("checked-one"), true, &checked);
  INFO(s.error_message());
  REQUIRE(s.ok());
  CHECK(checked.id() == "checked-one");
  CHECK(checked.milestones_size() == 12);
  CHECK(checked.milestones(11).expert_time_s() > checked.milestones(0).expert_time_s());
  CHECK(stored("checked-one") == StatusCode::NOT_FOUND);
  // Checked twice, still nothing: then saved, and a check of the same id is refused as an
  // upload of it is.
  REQUIRE(upload(RoutineWithId("checked-one"), true, &checked).ok());
  v1::Routine saved;
  REQUIRE(upload(RoutineWithId("checked-one"), false, &saved).ok());
  CHECK(stored("checked-one") == StatusCode::OK);
  const grpc::Status again_check = upload(RoutineWithId("checked-one"), true, &checked);
  const grpc::Status again_upload = upload(RoutineWithId("checked-one"), false, &saved);
  CHECK(again_check.error_code() == StatusCode::ALREADY_EXISTS);
  CHECK(again_upload.error_code() == StatusCode::ALREADY_EXISTS);
  CHECK(again_check.error_message() == again_upload.error_message());

  // A broken file gets the upload's own message, line and all.
  std::string broken = RoutineWithId("broken-one");
  broken.replace(broken.find("milestone "), 10, "milestone\n  bogus_joint flexion 3\nmilestone ");
  const grpc::Status bad_check = upload(broken, true, &checked);
  const grpc::Status bad_upload = upload(broken, false, &saved);
  CHECK(bad_check.error_code() == StatusCode::INVALID_ARGUMENT);
  CHECK(bad_check.error_message() == bad_upload.error_message());
  CHECK(bad_check.error_message().find("routine_file:") != std::string::npos);
  CHECK(stored("broken-one") == StatusCode::NOT_FOUND);

  // An expert take that does not fit is refused by the check too.
  v1::UploadRoutineRequest req;
  req.set_routine_file(RoutineWithId("misfit"));
  Take short_take = *BuiltinExpertTake("sun-salutation");
  short_take.frames.resize(50);
  req.set_expert_take(EncodeTake(short_take));
  req.set_check_only(true);
  auto ctx = Ctx(token);
  s = routines->UploadRoutine(ctx.get(), req, &checked);
  CHECK(s.error_code() == StatusCode::INVALID_ARGUMENT);
  CHECK(s.error_message().find("does not fit the routine") != std::string::npos);

  // A player may not check any more than upload.
  server.CreateAccount("pat", v1::ROLE_PLAYER);
  const std::string player = server.Login("pat");
  req.set_expert_take("");
  ctx = Ctx(player);
  CHECK(routines->UploadRoutine(ctx.get(), req, &checked).error_code() ==
        StatusCode::PERMISSION_DENIED);
}

}  // namespace
}  // namespace emotion::testing
