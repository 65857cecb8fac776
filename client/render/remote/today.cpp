#include "remote/today.h"

#include <grpcpp/grpcpp.h>

#include <cmath>

#include "emotion/client/connection.h"
#include "emotion/v1/programme.grpc.pb.h"
#include "emotion/v1/routines.grpc.pb.h"
#include "remote/proto_convert.h"
#include "remote/session_calls.h"

namespace emotion::render {
namespace {

constexpr double kRetryEveryS = 1.0;
constexpr double kRetryForS = 30.0;

class GrpcHomeProgramme final : public HomeProgramme {
 public:
  explicit GrpcHomeProgramme(client::Connection connection)
      : connection_(std::move(connection)),
        programmes_(v1::Programmes::NewStub(connection_.channel)),
        routines_(v1::Routines::NewStub(connection_.channel)) {}

  Result<TodayView> Fetch() override {
    v1::Programme programme;
    {
      grpc::ClientContext ctx;
      Prepare(ctx);
      const grpc::Status s = programmes_->GetProgramme(&ctx, v1::GetProgrammeRequest(), &programme);
      if (!s.ok()) return Failed("your programme could not be read", s);
    }
    v1::ListRoutinesResponse listed;
    {
      grpc::ClientContext ctx;
      Prepare(ctx);
      const grpc::Status s = routines_->ListRoutines(&ctx, v1::ListRoutinesRequest(), &listed);
      if (!s.ok()) return Failed("the routines could not be read", s);
    }
    return TodayFromProto(programme, listed);
  }

  Result<std::int64_t> Start(const std::string& routine_id) override {
    v1::StartSessionRequest req;
    req.set_routine_id(routine_id);
    req.set_mode(v1::SESSION_MODE_LIVE);
    return StartSessionCall(connection_, req, "the session did not start");
  }

  Status End(std::int64_t session_id) override {
    return EndSessionCall(connection_, session_id, "the session did not end");
  }

  Status Rate(std::int64_t session_id, int exertion, int pain) override {
    v1::RateSessionRequest req;
    req.set_session_id(session_id);
    req.set_exertion(static_cast<std::uint32_t>(exertion));
    req.set_pain(static_cast<std::uint32_t>(pain));
    v1::RateSessionResponse out;
    grpc::ClientContext ctx;
    Prepare(ctx);
    const grpc::Status s = programmes_->RateSession(&ctx, req, &out);
    if (s.error_code() == grpc::StatusCode::FAILED_PRECONDITION)
      return Status::FailedPrecondition(s.error_message());
    if (!s.ok()) return Failed("the rating was not stored", s);
    return Status::Ok();
  }

 private:
  static Status Failed(const std::string& what, const grpc::Status& s) {
    return Status::Io(what + ": " + s.error_message());
  }
  void Prepare(grpc::ClientContext& ctx) const { PrepareCall(connection_, ctx); }
  client::Connection connection_;
  std::unique_ptr<v1::Programmes::Stub> programmes_;
  std::unique_ptr<v1::Routines::Stub> routines_;
};

// Whether state.view has the session just done as over: its score, or that it has none (ended
// early), is final.
bool SessionSettled(const TodayState& state) {
  return !state.view.recent.empty() && state.view.recent.front().id == state.session_id &&
         state.view.recent.front().over;
}

// The comparison to say when the newest session of state.view is the one just done and has its
// score; empty otherwise.
std::string ComparisonOfTheSession(const TodayState& state) {
  const bool scored = SessionSettled(state) && std::isfinite(state.view.recent.front().score);
  return scored ? OwnSummary(state.view) : std::string();
}

// Back on the today screen with the programme read again, and the comparison to say. Right after
// a session (`after_session`) the server may still be storing its feedback: then the programme
// is read again every second, for up to 30 s, until the session has its score (StepToday).
TodayStep GoHome(TodayState& state, HomeProgramme& programme, bool after_session, double now) {
  TodayStep step;
  step.home = true;
  state.phase = TodayPhase::kToday;
  state.watching = false;
  state.pending.reset();
  state.compare_until = 0;
  Result<TodayView> view = programme.Fetch();
  if (view.ok()) {
    state.view = std::move(view).value();
    step.say = ComparisonOfTheSession(state);
  } else {
    state.result = view.status().message();
  }
  // Read again while the session is not over there yet, or the programme could not be read.
  if (after_session && !SessionSettled(state)) {
    state.compare_until = now + kRetryForS;
    state.retry_at = now + kRetryEveryS;
  }
  return step;
}

// Reads the programme again while the session just done has no score yet.
TodayStep AwaitComparison(TodayState& state, HomeProgramme& programme, double now) {
  if (now > state.compare_until) {
    state.compare_until = 0;
    return {};
  }
  state.retry_at = now + kRetryEveryS;
  Result<TodayView> view = programme.Fetch();
  if (!view.ok()) return {};  // tried again in a second
  state.view = std::move(view).value();
  TodayStep step;
  step.say = ComparisonOfTheSession(state);
  if (SessionSettled(state)) state.compare_until = 0;
  return step;
}

TodayStep TryRate(TodayState& state, HomeProgramme& programme, std::pair<int, int> rating,
                  double now) {
  const Status s = programme.Rate(state.session_id, rating.first, rating.second);
  if (s.code() == ErrorCode::kFailedPrecondition && now < state.give_up_at) {
    state.pending = rating;  // the feedback is still being stored: once it is, the session is over
    state.retry_at = now + kRetryEveryS;
    state.result = "saving your rating...";
    return {};
  }
  if (!s.ok()) {
    state.pending.reset();
    state.result = s.message();
    return {};
  }
  state.result.clear();
  TodayStep step = GoHome(state, programme, true, now);
  if (state.result.empty()) {
    state.result = "Thank you. Effort " + std::to_string(rating.first) + " (" +
                   ExertionWords(rating.first) + "), pain " + std::to_string(rating.second) + " (" +
                   PainWords(rating.second) + "), saved with session " +
                   std::to_string(state.session_id) + ".";
  }
  return step;
}

}  // namespace

Result<std::unique_ptr<HomeProgramme>> HomeProgramme::Connect(const RemoteOptions& options) {
  Result<client::Connection> connection = ConnectFor(options);
  if (!connection.ok()) return connection.status();
  if (connection->token.empty())
    return Status::FailedPrecondition("not logged in: emotionctl login first");
  return std::unique_ptr<HomeProgramme>(new GrpcHomeProgramme(std::move(*connection)));
}

TodayStep StepToday(TodayState& state, HomeProgramme& programme, const TodayPress& press,
                    bool session_over, double now) {
  switch (state.phase) {
    case TodayPhase::kToday: {
      if (press.refresh) {
        state.result.clear();
        TodayStep step = GoHome(state, programme, false, now);
        step.say.clear();
        return step;
      }
      if (!press.start) {
        if (state.compare_until > 0 && now >= state.retry_at)
          return AwaitComparison(state, programme, now);
        return {};
      }
      state.compare_until = 0;
      Result<std::int64_t> id = programme.Start(*press.start);
      if (!id.ok()) {
        state.result = id.status().message();
        return {};
      }
      state.phase = TodayPhase::kSession;
      state.session_id = *id;
      state.routine_id = *press.start;
      state.watching = false;  // until the caller has opened the watch
      state.result = "session " + std::to_string(*id) + " started: the sensors' agent joins it";
      TodayStep step;
      step.watch = *id;
      return step;
    }
    case TodayPhase::kSession:
      if (press.end) {
        if (Status s = programme.End(state.session_id); !s.ok()) {
          state.result = s.message();
          return {};
        }
        state.phase = TodayPhase::kRating;
        state.result = "session " + std::to_string(state.session_id) + " ended";
      } else if (session_over && state.watching) {
        state.phase = TodayPhase::kRating;
        state.result = "routine done";
      }
      return {};
    case TodayPhase::kRating:
      if (press.skip) {
        state.result.clear();
        return GoHome(state, programme, true, now);
      }
      if (press.rate) {
        state.give_up_at = now + kRetryForS;
        return TryRate(state, programme, *press.rate, now);
      }
      if (state.pending && now >= state.retry_at)
        return TryRate(state, programme, *state.pending, now);
      return {};
  }
  return {};
}

}  // namespace emotion::render
