// The agent's tests against the emotion-server program (tests/support/server_process.h): a fresh
// folder and database with an admin, and the server running on it.
#pragma once

#include <memory>
#include <string>

#include "server_process.h"
#include "temp_dir.h"

namespace emotion::agent::testing {

using emotion::testing::ServerProcess;

// A temporary folder with a database that has the admin ("admin", "admin-password-1"), and
// emotion-server running on it (a test may stop it and start another on the same port).
struct FreshServer {
  emotion::testing::TempDir dir;
  std::string db = dir.file("x.db");
  std::unique_ptr<ServerProcess> server;
  FreshServer() {
    ServerProcess::CreateAdmin(db, "admin", "admin-password-1");
    server = std::make_unique<ServerProcess>(db, dir.path().string());
  }
  std::string address() const { return server->address(); }
};

}  // namespace emotion::agent::testing
