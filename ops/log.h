// What every program tells its operators as it runs: one line per event, with stable keys an
// operator can search for (docs/operations.md, "Logs"). On standard error the line is
//   emotion-server: storing frames failed: disk I/O error event=store_failed code=INTERNAL
// (the message, then key=value pairs, a value with a space or a quote in quotes). Run by systemd
// with standard error going to the journal (JOURNAL_STREAM names it), the same event goes to the
// journal as structured fields instead: MESSAGE, PRIORITY, SYSLOG_IDENTIFIER and EMOTION_<KEY>
// for each key (EMOTION_EVENT, EMOTION_SESSION, ...), so `journalctl EMOTION_SESSION=12` finds a
// session's lines. Never log a secret: a password, a token, a database URL's password
// (storage::Redacted). Thread-safe.
#pragma once

#include <initializer_list>
#include <string>
#include <string_view>

namespace emotion::ops {

enum class Severity { kError = 3, kWarning = 4, kNotice = 5, kInfo = 6 };  // syslog's priorities

struct Field {
  std::string_view key;  // lower case, [a-z_]: session, account, replica, code, ...
  std::string value;
};

// The name lines begin with ("emotion-server"); set once at the start of main().
void SetProgram(std::string_view program);

// One event: `event` is its stable name (store_failed, lease_taken_over, ...), `message` says it
// for a person.
void Log(Severity severity, std::string_view event, std::string_view message,
         std::initializer_list<Field> fields = {});

// The line Log writes to standard error, without its newline.
std::string FormatLine(std::string_view program, std::string_view event, std::string_view message,
                       std::initializer_list<Field> fields);

}  // namespace emotion::ops
