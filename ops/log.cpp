#include "ops/log.h"

#include <sys/stat.h>
#include <sys/uio.h>
#include <systemd/sd-journal.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "emotion/mutex.h"

namespace emotion::ops {
namespace {

Mutex program_mu;
std::string program_name ABSL_GUARDED_BY(program_mu) = "emotion";

// Whether standard error is the journal's stream: JOURNAL_STREAM is "DEVICE:INODE" of the stream
// systemd connected, and still our standard error (not redirected since).
bool ToJournal() {
  static const bool journal = [] {
    const char* stream = std::getenv("JOURNAL_STREAM");
    struct stat st {};
    if (stream == nullptr || fstat(STDERR_FILENO, &st) != 0) return false;
    unsigned long long device = 0, inode = 0;
    if (std::sscanf(stream, "%llu:%llu", &device, &inode) != 2) return false;
    return device == static_cast<unsigned long long>(st.st_dev) &&
           inode == static_cast<unsigned long long>(st.st_ino);
  }();
  return journal;
}

bool NeedsQuotes(std::string_view value) {
  if (value.empty()) return true;
  for (char c : value) {
    if (c == ' ' || c == '"' || c == '=' || static_cast<unsigned char>(c) < 0x20) return true;
  }
  return false;
}

void AppendValue(std::string& out, std::string_view value) {
  if (!NeedsQuotes(value)) {
    out += value;
    return;
  }
  out += '"';
  for (char c : value) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += ' ';
    } else {
      out += c;
    }
  }
  out += '"';
}

// A key as the journal's field name: EMOTION_ and the key in upper case, [A-Z0-9_] only.
std::string JournalName(std::string_view key) {
  std::string name = "EMOTION_";
  for (char c : key) {
    name += std::isalnum(static_cast<unsigned char>(c))
                ? static_cast<char>(std::toupper(static_cast<unsigned char>(c)))
                : '_';
  }
  return name;
}

}  // namespace

void SetProgram(std::string_view program) {
  MutexLock lock(program_mu);
  program_name = std::string(program);
}

std::string FormatLine(std::string_view program, std::string_view event, std::string_view message,
                       std::initializer_list<Field> fields) {
  std::string line;
  line.reserve(program.size() + message.size() + 64);
  line += program;
  line += ": ";
  for (char c : message) line += c == '\n' ? ' ' : c;  // one line, whatever the message holds
  line += " event=";
  AppendValue(line, event);
  for (const Field& f : fields) {
    line += ' ';
    line += f.key;
    line += '=';
    AppendValue(line, f.value);
  }
  return line;
}

void Log(Severity severity, std::string_view event, std::string_view message,
         std::initializer_list<Field> fields) {
  std::string program;
  {
    MutexLock lock(program_mu);
    program = program_name;
  }
  if (ToJournal()) {
    std::vector<std::string> entries;
    entries.reserve(fields.size() + 4);
    entries.push_back("MESSAGE=" + std::string(message));
    entries.push_back("PRIORITY=" + std::to_string(static_cast<int>(severity)));
    entries.push_back("SYSLOG_IDENTIFIER=" + program);
    entries.push_back("EMOTION_EVENT=" + std::string(event));
    for (const Field& f : fields) entries.push_back(JournalName(f.key) + "=" + f.value);
    std::vector<iovec> iov;
    iov.reserve(entries.size());
    for (std::string& e : entries) iov.push_back({e.data(), e.size()});
    if (sd_journal_sendv(iov.data(), static_cast<int>(iov.size())) == 0) return;
    // The journal refused it: the line below still reaches it through standard error.
  }
  const std::string line = FormatLine(program, event, message, fields) + "\n";
  // One write, so that lines of two threads never interleave.
  (void)!write(STDERR_FILENO, line.data(), line.size());
}

}  // namespace emotion::ops
