#include "assets.h"

#include <utility>

#include "emotion/client/report.h"

namespace emotion::web {

extern const std::pair<std::string_view, std::string_view> kStaticFiles[];
extern const std::size_t kStaticFilesCount;

namespace {

std::string_view Embedded(std::string_view name) {
  for (std::size_t i = 0; i < kStaticFilesCount; ++i) {
    if (kStaticFiles[i].first == name) return kStaticFiles[i].second;
  }
  return {};
}

}  // namespace

std::optional<StaticFile> FindStatic(std::string_view name) {
  if (name == "portal.css") {
    static const std::string css = client::ReportCss() + std::string(Embedded(name));
    return StaticFile{"text/css; charset=utf-8", css};
  }
  if (name.size() > 3 && name.substr(name.size() - 3) == ".js") {
    const std::string_view js = Embedded(name);
    if (!js.empty()) return StaticFile{"text/javascript; charset=utf-8", js};
  }
  return std::nullopt;
}

}  // namespace emotion::web
