// The portal's static files, compiled in so the program needs nothing beside it: its style sheet
// and the live view's script (the only script; a Content-Security-Policy of script-src 'self'
// admits it and nothing inline).
#pragma once

#include <string>

namespace emotion::web {

const std::string& PortalCss();
const std::string& LiveScript();

}  // namespace emotion::web
