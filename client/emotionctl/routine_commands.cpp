#include <ostream>
#include "commands.h"
namespace emotion::ctl {
int RunRoutineCommand(Args&, std::ostream&, std::ostream& err) { return Fail(err, "todo"); }
}
