// `emotionctl report --expert E.take --player P.take -o report.html`: the therapist's report for
// takes on this computer (the remote `session report ID` writes the same page from the server).
#include <ostream>

#include "commands.h"
#include "emotion/client/report.h"
#include "emotion/feedback_options.h"
#include "emotion/take_file.h"
#include "files.h"

namespace emotion::ctl {
namespace {

constexpr const char* kUsage =
    "usage: emotionctl report --expert E.take --player P.take -o report.html [--patient NAME]\n";

}  // namespace

int RunReportCommand(Args& args, std::ostream& out, std::ostream& err) {
  if (Status s = args.Parse("report", {{"--expert", "E.take"},
                                       {"--player", "P.take"},
                                       {"-o", "report.html"},
                                       {"--patient", "NAME"}});
      !s.ok()) {
    return UsageError(err, s.message(), kUsage);
  }
  if (args.Has("--help")) {
    out << kUsage;
    return kExitOk;
  }
  if (!args.Rest().empty())
    return UsageError(err, "report: unexpected argument '" + args.Rest()[0] + "'", kUsage);
  const auto expert_path = args.Option("--expert");
  const auto player_path = args.Option("--player");
  const auto out_path = args.Option("-o");
  if (!expert_path || !player_path || !out_path) {
    return UsageError(err, "report: --expert, --player and -o are required", kUsage);
  }
  auto expert = ReadTakeFile(*expert_path);
  if (!expert.ok()) return Fail(err, expert.status().message());
  auto player = ReadTakeFile(*player_path);
  if (!player.ok()) return Fail(err, player.status().message());
  // A take from a live session carries what the gate did: rated with it, as the server rated it.
  auto feedback = ComputeFeedback(*expert, *player, FeedbackOptionsFor(player->info));
  if (!feedback.ok()) return Fail(err, feedback.status().message());
  auto routine = BuiltinRoutine(expert->info.routine);

  client::ReportInput in;
  in.patient = args.Option("--patient").value_or(player->info.player);
  in.session = *player_path;
  in.date = player->info.recorded_at;
  if (routine.ok()) in.routine = std::move(*routine);
  in.feedback = std::move(*feedback);
  in.expert = std::move(*expert);
  in.player = std::move(*player);
  if (auto s = WriteWholeFile(*out_path, client::RenderReportHtml(in)); !s.ok())
    return Fail(err, s.message());
  return kExitOk;
}

}  // namespace emotion::ctl
