// emotion-client: parses the command line and hands over to RunClient.
#include "app/client_app.h"

int main(int argc, char** argv) {
  using namespace emotion::render;
  ClientOptions options;
  emotion::ops::Flags flags("emotion-client", kClientSynopsis);
  DeclareFlags(flags, options);
  if (const int exit_code = flags.Finish(flags.Parse(argc, argv)); exit_code >= 0)
    return exit_code == 0 ? kExitOk : kExitUsage;
  if (const emotion::Status s = SanitizeOptions(options); !s.ok()) {
    flags.Refuse(s);
    return kExitUsage;
  }
  return RunClient(options);
}
