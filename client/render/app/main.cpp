// emotion-client: parses the command line and hands over to RunClient.
#include <iostream>
#include <string>
#include <vector>

#include "app/client_app.h"

int main(int argc, char** argv) {
  using namespace emotion::render;
  const std::vector<std::string> args(argv + 1, argv + argc);
  const emotion::Result<ClientOptions> options = ParseClientOptions(args);
  if (!options.ok()) {
    std::cerr << "emotion-client: " << options.status().message() << "\n" << ClientUsage();
    return kExitUsage;
  }
  if (options->help) {
    std::cout << ClientUsage();
    return kExitOk;
  }
  return RunClient(*options);
}
