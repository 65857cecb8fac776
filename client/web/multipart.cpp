#include "multipart.h"

#include <algorithm>
#include <cctype>

namespace emotion::web {
namespace {

constexpr std::size_t kMaxParts = 16;
constexpr std::size_t kMaxPartHeaderBytes = 4096;

std::string Lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return out;
}

// The value of `key` in a header's parameters (`form-data; name="routine"; filename="a.txt"`).
std::string Parameter(std::string_view header, std::string_view key) {
  const std::string lower = Lower(header);
  std::size_t at = 0;
  while ((at = lower.find(key, at)) != std::string::npos) {
    const bool starts = at == 0 || lower[at - 1] == ';' || lower[at - 1] == ' ';
    const std::size_t eq = at + key.size();
    if (starts && eq < header.size() && header[eq] == '=') {
      std::string_view v = header.substr(eq + 1);
      if (!v.empty() && v.front() == '"') {
        const auto close = v.find('"', 1);
        return std::string(
            v.substr(1, close == std::string_view::npos ? std::string_view::npos : close - 1));
      }
      return std::string(v.substr(0, v.find(';')));
    }
    at = eq;
  }
  return {};
}

}  // namespace

Result<std::vector<FormPart>> ParseMultipart(std::string_view content_type, std::string_view body) {
  if (Lower(content_type.substr(0, 19)) != "multipart/form-data") {
    return Status::InvalidArgument("the form was not sent as multipart/form-data");
  }
  const std::string boundary = Parameter(content_type, "boundary");
  if (boundary.empty() || boundary.size() > 70) {
    return Status::InvalidArgument("the Content-Type names no boundary of 1 to 70 characters");
  }
  const std::string delimiter = "--" + boundary;
  std::size_t at = body.find(delimiter);
  if (at == std::string_view::npos)
    return Status::InvalidArgument("the body does not start with its boundary");
  std::vector<FormPart> parts;
  for (;;) {
    at += delimiter.size();
    if (body.substr(at, 2) == "--") return parts;  // the closing delimiter
    if (body.substr(at, 2) != "\r\n") {
      return Status::InvalidArgument("a boundary at byte " + std::to_string(at) +
                                     " is not followed by a line end");
    }
    at += 2;
    const std::size_t headers_end = body.find("\r\n\r\n", at);
    if (headers_end == std::string_view::npos || headers_end - at > kMaxPartHeaderBytes) {
      return Status::InvalidArgument("part " + std::to_string(parts.size() + 1) +
                                     "'s headers do not end within 4 KiB");
    }
    FormPart part;
    std::string_view headers = body.substr(at, headers_end - at);
    while (!headers.empty()) {
      const auto eol = headers.find("\r\n");
      const std::string_view line = headers.substr(0, eol);
      headers = eol == std::string_view::npos ? std::string_view() : headers.substr(eol + 2);
      const auto colon = line.find(':');
      if (colon != std::string_view::npos &&
          Lower(line.substr(0, colon)) == "content-disposition") {
        part.name = Parameter(line.substr(colon + 1), "name");
        part.filename = Parameter(line.substr(colon + 1), "filename");
      }
    }
    if (part.name.empty()) {
      return Status::InvalidArgument("part " + std::to_string(parts.size() + 1) +
                                     " has no Content-Disposition name");
    }
    const std::size_t data_start = headers_end + 4;
    const std::size_t next = body.find("\r\n" + delimiter, data_start);
    if (next == std::string_view::npos) {
      return Status::InvalidArgument("part '" + part.name.substr(0, 32) +
                                     "' has no closing boundary (the upload was cut short?)");
    }
    part.data = std::string(body.substr(data_start, next - data_start));
    parts.push_back(std::move(part));
    if (parts.size() > kMaxParts) return Status::InvalidArgument("the form has more than 16 parts");
    at = next + 2;
  }
}

}  // namespace emotion::web
