#include "emotion/take_file.h"
#include "server/live/live_session.h"
#include "server/live/routine_cache.h"
#include "server/rpc/access.h"
#include "server/rpc/grpc_status.h"
#include "server/rpc/proto_convert.h"
#include "server/rpc/services.h"

namespace emotion::server {

namespace {

ApiStatus ListRoutines(Store& store, RoutineCache& routines, const Caller& caller,
                       const v1::ListRoutinesRequest& req, v1::ListRoutinesResponse* out) {
  std::optional<std::int64_t> patient;
  if (req.patient_id() != 0) {
    auto p = PatientFor(store, caller, req.patient_id());
    if (!p.ok()) return p.status();
    patient = *p;
  }
  auto listed = store.routines().ListRoutines(patient);
  if (!listed.ok()) return listed.status();
  for (const RoutineRecord& r : *listed) {
    auto parsed = routines.Get(r.id);
    if (!parsed.ok()) return parsed.status();
    ToProto((*parsed)->routine, *(*parsed)->expert, out->add_routines());
  }
  return ApiStatus::Ok();
}

ApiStatus GetRoutine(Store& store, RoutineCache& routines, const v1::GetRoutineRequest& req,
                     v1::Routine* out) {
  if (req.id().empty()) return ApiStatus::InvalidArgument("routine id is empty");
  if (req.id().size() > 64) return ApiStatus::InvalidArgument("routine id is longer than 64");
  auto record = store.routines().GetRoutine(req.id());  // the expert take's bytes go out as stored
  if (!record.ok()) return record.status();
  auto parsed = routines.Get(req.id());
  if (!parsed.ok()) return parsed.status();
  ToProto((*parsed)->routine, *(*parsed)->expert, out);
  out->set_expert_take(record->expert_take);
  out->set_source_text(record->source_text);
  return ApiStatus::Ok();
}

ApiStatus UploadRoutine(Store& store, const ServiceOptions& options, const Caller& caller,
                        const v1::UploadRoutineRequest& req, v1::Routine* out) {
  if (ApiStatus s = RequireRole(caller, {Role::kTherapist, Role::kAdmin}, "upload routines");
      !s.ok()) {
    return s;
  }
  if (req.routine_file().empty()) return ApiStatus::InvalidArgument("routine_file is empty");
  if (req.routine_file().size() > options.max_routine_file_bytes) {
    return ApiStatus::InvalidArgument("routine_file is larger than " +
                                      std::to_string(options.max_routine_file_bytes) + " bytes");
  }
  if (req.expert_take().size() > options.max_expert_take_bytes) {
    return ApiStatus::InvalidArgument("expert_take is larger than " +
                                      std::to_string(options.max_expert_take_bytes) + " bytes");
  }
  auto routine = ParseRoutine(req.routine_file(), "routine_file");
  if (!routine.ok()) return ApiStatus::InvalidArgument(routine.status().message());
  if (ApiStatus s = ValidateAccountName(routine->id, "routine id"); !s.ok()) return s;
  Take expert;
  if (req.expert_take().empty()) {
    // The take a routine file makes is stored like an uploaded one, and bounded the same: a file
    // of a few kilobytes could otherwise have the server make and keep tens of megabytes.
    const std::size_t frames = ExpertTakeFrames(*routine);
    const std::size_t bytes = TakeFileBytes(frames);
    if (bytes > options.max_expert_take_bytes) {
      return ApiStatus::InvalidArgument(
          "the expert take this routine makes would be " + std::to_string(bytes / (1 << 20)) +
          " MiB (" + std::to_string(frames) + " frames); an expert take may be at most " +
          std::to_string(options.max_expert_take_bytes / (1 << 20)) +
          " MiB: shorten the moves and holds, or lower rate_hz");
    }
    expert = MakeExpertTake(*routine);
  } else {
    auto decoded = DecodeTake(req.expert_take());
    if (!decoded.ok()) {
      return ApiStatus::InvalidArgument("expert_take: " + decoded.status().message());
    }
    expert = std::move(*decoded);
  }
  // The coach must be able to run it: markers 1..N matching the milestones.
  if (auto playback = GatedPlayback::Create(expert, *routine); !playback.ok()) {
    return ApiStatus::InvalidArgument("expert_take does not fit the routine: " +
                                      playback.status().message());
  }
  if (req.check_only()) {
    const ApiStatus exists = store.routines().CheckExists(routine->id);
    if (exists.ok()) {
      return ApiStatus::AlreadyExists("a routine with id '" + routine->id +
                                      "' exists already; give the new one another id");
    }
    if (exists.code() != ApiCode::kNotFound) return exists;
  } else {
    RoutineRecord record{routine->id, routine->title, req.routine_file(), EncodeTake(expert)};
    if (ApiStatus s = store.routines().AddRoutine(record, caller.id()); !s.ok()) return s;
  }
  ToProto(*routine, expert, out);
  return ApiStatus::Ok();
}

ApiStatus AssignRoutine(Store& store, const Caller& caller, const v1::AssignRoutineRequest& req) {
  if (ApiStatus s = RequireRole(caller, {Role::kTherapist, Role::kAdmin}, "assign routines");
      !s.ok()) {
    return s;
  }
  if (req.patient_id() <= 0) return ApiStatus::InvalidArgument("patient_id must be positive");
  if (req.routine_id().empty()) return ApiStatus::InvalidArgument("routine_id is empty");
  auto patient = PatientFor(store, caller, req.patient_id());
  if (!patient.ok()) return patient.status();
  return store.routines().AssignRoutine(*patient, req.routine_id(), caller.id());
}

}  // namespace

grpc::Status RoutinesService::ListRoutines(grpc::ServerContext* ctx,
                                           const v1::ListRoutinesRequest* req,
                                           v1::ListRoutinesResponse* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(server::ListRoutines(store_, routines_, *caller, *req, out));
}

grpc::Status RoutinesService::GetRoutine(grpc::ServerContext* ctx, const v1::GetRoutineRequest* req,
                                         v1::Routine* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(server::GetRoutine(store_, routines_, *req, out));
}

grpc::Status RoutinesService::UploadRoutine(grpc::ServerContext* ctx,
                                            const v1::UploadRoutineRequest* req, v1::Routine* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(server::UploadRoutine(store_, options_, *caller, *req, out));
}

grpc::Status RoutinesService::AssignRoutine(grpc::ServerContext* ctx,
                                            const v1::AssignRoutineRequest* req,
                                            v1::AssignRoutineResponse*) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(server::AssignRoutine(store_, *caller, *req));
}

}  // namespace emotion::server
