// The reminder's settings file from any bytes: parsed or refused with a message, never more;
// settings that parse are written and read back as they were.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "reminder.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const emotion::Result<emotion::ctl::ReminderSettings> parsed =
      emotion::ctl::ParseReminderSettings(text, "fuzz");
  if (!parsed.ok()) {
    if (parsed.status().message().empty()) std::abort();
    return 0;
  }
  const emotion::Result<emotion::ctl::ReminderSettings> again =
      emotion::ctl::ParseReminderSettings(emotion::ctl::ReminderSettingsText(*parsed), "again");
  if (!again.ok() || !(*again == *parsed)) std::abort();
  return 0;
}
