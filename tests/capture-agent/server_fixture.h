// What the agent's tests against the real server share: accounts and a live session made through
// the server's own API, the stored take read back through History, the agent wired to the
// simulated player, and waiting on a condition in another process with a deadline.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "capture-agent/agent.h"
#include "capture-agent/sources/sim/sim_source.h"
#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/history.grpc.pb.h"
#include "emotion/v1/metadata.h"

namespace emotion::agent::testing {

struct Player {
  std::string token;
  std::int64_t session_id = 0;
};

std::shared_ptr<grpc::Channel> Channel(const std::string& address);
// Against a TLS server: the CA (PEM) the fixture's channels trust from now on; empty: plain text.
void TrustCa(const std::string& pem);
using v1::Authorize;  // the bearer token on a call, as every client sends it
std::string LoginAs(v1::Accounts::Stub& accounts, const std::string& name,
                    const std::string& password);
// The admin ("admin", "admin-password-1") registers `name`, password "<name>-password-1", as
// `role`.
void Register(const std::string& address, const std::string& name, v1::Role role);
// An admin creates "player1", who logs in and (if asked) starts a live session of the sun
// salutation.
Player MakePlayerWithSession(const std::string& address, bool start_session = true);

// Whether the player's session is finished (History.GetSession says so).
bool SessionFinished(const std::string& address, const Player& p);

// Every frame the server stored for the player's session, in order.
std::vector<v1::TakeFrame> StoredTake(const std::string& address, const Player& p);
// The stored take holds sequences 1..N, each once, with the spool's poses and times.
void CheckCompleteAndEqualToSpool(const std::vector<v1::TakeFrame>& stored,
                                  const std::string& spool_path);
// The same for the spool's first stored.size() frames (the spool may hold more: frames after a
// session finished are acked but not stored).
void CheckEqualToSpoolStart(const std::vector<v1::TakeFrame>& stored,
                            const std::string& spool_path);

// Upload options with short backoffs, so tests do not wait on reconnects.
UploaderOptions FastUploadOptions(const std::string& address, const std::string& token);

// An agent on the simulated player (noise on, so every frame differs), uploading to `address`
// with FastUploadOptions; notices are appended to `notices` under `mu`.
std::unique_ptr<Agent> MakeAgent(const std::string& spool, const std::string& address,
                                 const std::string& token, std::vector<std::string>* notices,
                                 std::mutex* mu, double tempo = 1.0);
// The same on a simulated player of `sim`'s options.
std::unique_ptr<Agent> MakeAgent(const std::string& spool, const std::string& address,
                                 const std::string& token, std::vector<std::string>* notices,
                                 std::mutex* mu, const SimOptions& sim);

// Polls a real condition with a deadline (acks come from another process).
bool Eventually(const std::function<bool()>& done,
                std::chrono::seconds timeout = std::chrono::seconds(20));

// A TCP port on 127.0.0.1 that was free a moment ago.
int FreePort();

}  // namespace emotion::agent::testing
