#include "templates.h"

#include <cstddef>
#include <utility>

namespace emotion::web {

// client/web/templates/*.html, by file name (emotion_embed_files).
extern const std::pair<std::string_view, std::string_view> kTemplateFiles[];
extern const std::size_t kTemplateFilesCount;

const client::TemplateSet& PortalTemplates() {
  static const auto* set = new client::TemplateSet(
      "the portal", std::span<const client::EmbeddedFile>(kTemplateFiles, kTemplateFilesCount));
  return *set;
}

std::string RenderTemplate(std::string_view name, const View& view) {
  return PortalTemplates().Render(name, view);
}

std::string CheckTemplate(std::string_view name, const std::string& source) {
  return PortalTemplates().Check(std::string(name) + ".html", source);
}

std::string CheckTemplates() { return PortalTemplates().CheckAll(); }

}  // namespace emotion::web
