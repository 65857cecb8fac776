#include <ostream>
#include "commands.h"
namespace emotion::ctl {
int RunTakeCommand(Args&, std::ostream&, std::ostream& err) { return Fail(err, "todo"); }
}
