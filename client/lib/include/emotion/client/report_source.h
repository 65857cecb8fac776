// The therapist's report (report.h) gathered from a session server: the session, its feedback,
// the player's take, the routine with its expert take, the patient's name and their progress in
// that routine, each with the caller's token, so the server decides what the caller may see.
// emotionctl's `session report` and the web portal's session page both come through here.
#pragma once

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <memory>
#include <string>

#include "emotion/client/report.h"
#include "emotion/status.h"

namespace emotion::client {

// "2026-12-13 10:00" (UTC) for Unix seconds; "-" for 0.
std::string DateText(std::int64_t unix_s);

// A call that failed, with the server's status, or a reply that did not decode.
struct ReportError {
  grpc::Status status;  // OK when the server answered but its reply was bad
  std::string message;  // what failed: "the player's take: ..."
};

// The session's take as the server exports it (History.ExportTakeStream, format "take"; from a
// server before 0.4, History.ExportTake), decoded and checked: its frames and, for a finished
// live session, what the gate did at each milestone (TakeInfo::gate), with which the server
// computed its feedback. On failure returns false and says why in `error`.
bool FetchSessionTake(const std::shared_ptr<grpc::Channel>& channel, const std::string& token,
                      std::int64_t session_id, Take& out, ReportError& error);

// Fills `out`; on failure returns false and says why in `error`. A patient's name the caller may
// not look up stays "patient <id>"; progress the server will not give stays empty.
bool FetchReport(const std::shared_ptr<grpc::Channel>& channel, const std::string& token,
                 std::int64_t session_id, ReportInput& out, ReportError& error);

}  // namespace emotion::client
