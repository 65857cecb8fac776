// emotionctl's connection to the session server, which every remote command uses: the channel,
// the caller's token on every call, a failed call printed as the server put it, and a patient
// named by id or account name.
#pragma once

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <ostream>
#include <string>

#include "args.h"
#include "emotion/client/connection.h"
#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/history.grpc.pb.h"
#include "emotion/v1/programme.grpc.pb.h"
#include "emotion/v1/routines.grpc.pb.h"
#include "emotion/v1/sessions.grpc.pb.h"

namespace emotion::ctl {

// The remote commands' usage text (remote_commands.cpp).
extern const char* const kRemoteUsage;

// A positive decimal id of at most 18 digits.
bool ParseId(const std::string& text, std::int64_t* out);

// One connection to the server, with the caller's token on every call.
class Remote {
 public:
  Remote(Args& args, std::ostream& out, std::ostream& err);

  const std::string& error() const { return error_; }
  const std::string& token_problem() const { return token_problem_; }
  std::ostream& out() { return out_; }
  std::ostream& err() { return err_; }
  Args& args() { return args_; }
  const std::string& server() const { return connection_.server; }
  const std::string& token_file() const { return connection_.token_file; }

  std::unique_ptr<grpc::ClientContext> Ctx(bool with_token = true) {
    return v1::CallContext(with_token ? connection_.token : std::string(),
                           std::chrono::seconds(60));
  }
  bool logged_in() const { return !connection_.token.empty(); }
  const std::string& token() const { return connection_.token; }

  std::unique_ptr<v1::Accounts::Stub> accounts() {
    return v1::Accounts::NewStub(connection_.channel);
  }
  const std::shared_ptr<grpc::Channel>& channel() const { return connection_.channel; }
  std::unique_ptr<v1::Routines::Stub> routines() {
    return v1::Routines::NewStub(connection_.channel);
  }
  std::unique_ptr<v1::Sessions::Stub> sessions() {
    return v1::Sessions::NewStub(connection_.channel);
  }
  std::unique_ptr<v1::History::Stub> history() { return v1::History::NewStub(connection_.channel); }
  std::unique_ptr<v1::Programmes::Stub> programmes() {
    return v1::Programmes::NewStub(connection_.channel);
  }

  // Prints a failed call as the server put it.
  int Failed(const grpc::Status& s);
  // A patient named by id or account name: the id, 0 for the caller themselves (a player naming
  // themselves), or nothing with the failure printed and its exit code in `exit_code`.
  std::optional<std::int64_t> Patient(const std::string& who, int* exit_code);

  std::string token_for_save;

 private:
  Args& args_;
  std::ostream& out_;
  std::ostream& err_;
  client::Connection connection_;
  std::string token_problem_;  // why the token file did not read, if it did not
  std::string error_;
};

// `programme show|history|set` and `session rate ID` (programme_commands.cpp).
int ProgrammeCommand(Remote& r);
int RateSession(Remote& r, std::int64_t session_id);
// `reminder [status|on [HH:MM]|off|snooze [MINUTES]|check]` (reminder_commands.cpp).
int ReminderCommand(Remote& r);

}  // namespace emotion::ctl
