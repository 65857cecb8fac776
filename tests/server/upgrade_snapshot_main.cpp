// upgrade_snapshot --server HOST:PORT --admin NAME --password-file F -o FILE: writes what that
// server serves (upgrade_snapshot.h). tests/data/upgrades/make-fixture.sh runs it against each
// released version's server to record what the upgrade test expects.
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "upgrade_snapshot.h"

int main(int argc, char** argv) {
  std::string server, admin, password_file, out;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--server")
      server = argv[i + 1];
    else if (flag == "--admin")
      admin = argv[i + 1];
    else if (flag == "--password-file")
      password_file = argv[i + 1];
    else if (flag == "-o")
      out = argv[i + 1];
    else {
      std::cerr << "upgrade_snapshot: unknown flag " << flag << "\n";
      return 2;
    }
  }
  if (server.empty() || admin.empty() || password_file.empty() || out.empty() || argc % 2 != 1) {
    std::cerr
        << "usage: upgrade_snapshot --server HOST:PORT --admin NAME --password-file F -o FILE\n";
    return 2;
  }
  std::ifstream in(password_file);
  std::string password;
  if (!std::getline(in, password)) {
    std::cerr << "upgrade_snapshot: cannot read " << password_file << "\n";
    return 1;
  }
  auto blocks = emotion::testing::TakeSnapshot(
      grpc::CreateChannel(server, grpc::InsecureChannelCredentials()), admin, password);
  if (!blocks.ok()) {
    std::cerr << "upgrade_snapshot: " << blocks.status().message() << "\n";
    return 1;
  }
  std::ofstream file(out, std::ios::binary);
  file << emotion::testing::PrintSnapshot(*blocks);
  if (!file.flush()) {
    std::cerr << "upgrade_snapshot: cannot write " << out << "\n";
    return 1;
  }
  return 0;
}
