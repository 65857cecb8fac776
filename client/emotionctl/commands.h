// emotionctl's command groups. Each takes the arguments after its group name and returns the
// process exit code: 0 success, 1 failure (the error printed), 2 usage error (usage printed).
#pragma once

#include <iosfwd>

#include "args.h"

namespace emotion::ctl {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

int RunRoutineCommand(Args& args, std::ostream& out, std::ostream& err);   // routine_commands.cpp
int RunTakeCommand(Args& args, std::ostream& out, std::ostream& err);      // take_commands.cpp
int RunFeedbackCommand(Args& args, std::ostream& out, std::ostream& err);  // feedback_command.cpp
int RunSynthCommand(Args& args, std::ostream& out, std::ostream& err);     // feedback_command.cpp
int RunReportCommand(Args& args, std::ostream& out, std::ostream& err);    // report_command.cpp
// `take import --format mtmanager`, its arguments after the verb (mtmanager_command.cpp).
int ImportMtManager(Args& args, std::ostream& out, std::ostream& err);
int ImportMtb(Args& args, std::ostream& out, std::ostream& err);
// The remote commands (login, patients, sessions, session, progress, account, assign, ...) get
// the group name as well, and the global --server/--ca options (remote_commands.cpp).
int RunRemoteCommand(const std::string& group, Args& args, std::ostream& out, std::ostream& err);
bool IsRemoteCommand(const std::string& group);

// Prints a failure as "emotionctl: <what>" and returns kExitFailure.
int Fail(std::ostream& err, const std::string& what);
// Prints "emotionctl: <what>" and the usage text, returns kExitUsage.
int UsageError(std::ostream& err, const std::string& what, const char* usage);

}  // namespace emotion::ctl
