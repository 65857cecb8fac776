// emotionctl: the command line for players, therapists and admins. main() parses and dispatches;
// each command group lives in its own file (commands.h).
#include <iostream>
#include <string>
#include <vector>

#include "commands.h"

namespace {

constexpr const char* kUsage = R"(usage: emotionctl [--server HOST:PORT] [--ca FILE] COMMAND ...

Local commands:
  routine list                          the built-in routines
  routine show ID                       milestones and gate settings of a routine
  routine export ID -o FILE.take        write a routine's expert take
  routine author --take T.take [--like ID] -o FILE.routine
                                        a routine from a recording's holds (and FILE.take)
  take info FILE                        metadata, duration, milestones of a take file
  take export --format csv|bvh|opensense IN OUT
                                        convert a take file (opensense: OpenSim's .sto)
  take import --format csv IN.csv OUT.take [--routine ID] [--player NAME]
  take import --format opensense IN.sto OUT.take [--routine ID] [--player NAME]
  take import --format bvh IN.bvh OUT.take [--skeleton NAME|MAP_FILE] [--rate HZ]
                                        motion capture in (`emotionctl take --help`)
  take cut IN.take OUT.take --from S --to S [--milestones T,T,...]
  feedback --expert E.take --player P.take [--json]
  synth --expert E.take -o P.take [fault options; see `emotionctl synth --help`]
  report --expert E.take --player P.take -o report.html [--patient NAME]

Remote commands (need --server, default 127.0.0.1:50051; see `emotionctl help remote`):
  login, logout, whoami, passwd, patients, sessions PATIENT, session show|export|report ID,
  progress PATIENT, programme ..., reminder ..., account ..., assign ..., routine upload|assign ...
)";

}  // namespace

int main(int argc, char** argv) {
  using namespace emotion::ctl;
  Args args(std::vector<std::string>(argv + 1, argv + argc));
  const auto group = args.Next();
  if (!group || *group == "help") {
    if (group) {
      if (auto topic = args.Next();
          topic && IsRemoteCommand(*topic == "remote" ? "login" : *topic)) {
        Args help({"--help"});
        return RunRemoteCommand("help", help, std::cout, std::cerr);
      }
    }
    std::cout << kUsage;
    return group || args.WantsHelp() ? kExitOk : kExitUsage;
  }
  if (*group == "routine") {
    // `routine upload|assign` talk to a server; the rest are local.
    Args peek = args;
    const auto verb = peek.Next();
    if (verb && (*verb == "upload" || *verb == "assign")) {
      return RunRemoteCommand(*group, args, std::cout, std::cerr);
    }
    return RunRoutineCommand(args, std::cout, std::cerr);
  }
  if (*group == "take") return RunTakeCommand(args, std::cout, std::cerr);
  if (*group == "feedback") return RunFeedbackCommand(args, std::cout, std::cerr);
  if (*group == "synth") return RunSynthCommand(args, std::cout, std::cerr);
  if (*group == "report") return RunReportCommand(args, std::cout, std::cerr);
  if (IsRemoteCommand(*group)) return RunRemoteCommand(*group, args, std::cout, std::cerr);
  return UsageError(std::cerr, "unknown command '" + *group + "'", kUsage);
}
