#include "remote.h"

#include "commands.h"

namespace emotion::ctl {

bool ParseId(const std::string& text, std::int64_t* out) {
  if (text.empty() || text.size() > 18) return false;
  for (char c : text) {
    if (c < '0' || c > '9') return false;
  }
  *out = std::stoll(text);
  return *out > 0;
}

Remote::Remote(Args& args, std::ostream& out, std::ostream& err)
    : args_(args), out_(out), err_(err) {
  client::ConnectOptions options;
  options.server = args.Option("--server").value_or("");
  options.token_file = args.Option("--token-file").value_or("");
  options.ca_file = args.Option("--ca").value_or("");
  options.max_receive_bytes = 256 << 20;  // a whole take export
  Result<client::Connection> connection = client::Connect(options);
  if (!connection.ok()) {
    // Without the log-in, which `login` writes anew; other commands say why they cannot run.
    token_problem_ = connection.status().message();
    options.read_token = false;
    connection = client::Connect(options);
  }
  if (connection.ok()) {
    connection_ = std::move(connection).value();
  } else {
    error_ = connection.status().message();
    connection_.server = options.server.empty() ? client::kDefaultServer : options.server;
  }
}

int Remote::Failed(const grpc::Status& s) {
  if (s.error_code() == grpc::StatusCode::UNAUTHENTICATED) {
    return Fail(err_, s.error_message() + " (emotionctl --server " + server() + " login)");
  }
  if (s.error_code() == grpc::StatusCode::UNAVAILABLE) {
    return Fail(err_, "cannot reach the server at " + server() + ": " + s.error_message());
  }
  return Fail(err_, s.error_message());
}

std::optional<std::int64_t> Remote::Patient(const std::string& who, int* exit_code) {
  std::int64_t id = 0;
  if (ParseId(who, &id)) return id;
  v1::ListAccountsRequest req;
  req.set_name(who);
  v1::ListAccountsResponse resp;
  auto ctx = Ctx();
  grpc::Status s = accounts()->ListAccounts(ctx.get(), req, &resp);
  if (s.error_code() == grpc::StatusCode::PERMISSION_DENIED) {
    // A player may name only themselves.
    v1::Account me;
    auto ctx2 = Ctx();
    s = accounts()->WhoAmI(ctx2.get(), v1::WhoAmIRequest(), &me);
    if (s.ok() && me.name() == who) return std::int64_t{0};
    if (s.ok()) {
      *exit_code = Fail(err_, "you may see only your own data, not " + who + "'s");
      return std::nullopt;
    }
  }
  if (!s.ok()) {
    *exit_code = Failed(s);
    return std::nullopt;
  }
  if (resp.accounts_size() != 1) {
    *exit_code = Fail(err_, "no patient named '" + who + "' that you may see");
    return std::nullopt;
  }
  return resp.accounts(0).id();
}

}  // namespace emotion::ctl
