// The portal's static files (client/web/static/), compiled in so the program needs nothing beside
// it: its style sheet and its scripts (body.js draws a body, live.js runs the live view, editor.js
// the routine editor). A Content-Security-Policy of script-src 'self' admits them and nothing
// inline.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace emotion::web {

struct StaticFile {
  std::string_view content_type;  // "text/javascript; charset=utf-8", ...
  std::string_view body;
};

// The file served at /static/<name>, or nothing. portal.css is served after the report's own
// style sheet (client::ReportCss), which the session page's report needs.
std::optional<StaticFile> FindStatic(std::string_view name);

}  // namespace emotion::web
