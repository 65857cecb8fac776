// multipart/form-data (RFC 7578) as browsers send a form with files: the routine upload. The body
// is already bounded by the HTTP server; here every part's headers are bounded too, and a body
// that does not follow the format is refused with what was wrong.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "emotion/status.h"

namespace emotion::web {

struct FormPart {
  std::string name;      // the form field
  std::string filename;  // for a file; empty otherwise
  std::string data;
};

// `content_type` is the request's Content-Type header (it names the boundary).
Result<std::vector<FormPart>> ParseMultipart(std::string_view content_type, std::string_view body);

}  // namespace emotion::web
