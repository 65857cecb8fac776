#include "templates.h"

#include <map>
#include <stdexcept>
#include <utility>
#include <vector>

#include "emotion/client/report.h"

namespace emotion::web {

// client/web/templates/*.html, by file name (embed_static.cmake).
extern const std::pair<std::string_view, std::string_view> kTemplateFiles[];
extern const std::size_t kTemplateFilesCount;

namespace {

// The position and name of each {{>name}} in `source`, in order.
struct Include {
  std::size_t at = 0, length = 0;
  std::string name;
};
std::vector<Include> IncludesOf(const std::string& source) {
  std::vector<Include> out;
  for (std::size_t at = source.find("{{>"); at != std::string::npos;
       at = source.find("{{>", at + 3)) {
    const std::size_t end = source.find("}}", at);
    if (end == std::string::npos) break;  // the parser names the tag left open
    std::string name = source.substr(at + 3, end - at - 3);
    name.erase(0, name.find_first_not_of(' '));
    name.erase(name.find_last_not_of(' ') + 1);
    out.push_back({at, end + 2 - at, std::move(name)});
  }
  return out;
}

// The compiled-in templates' text, by name without ".html".
const std::map<std::string, std::string, std::less<>>& Sources() {
  static const auto* sources = [] {
    auto* m = new std::map<std::string, std::string, std::less<>>;
    for (std::size_t i = 0; i < kTemplateFilesCount; ++i) {
      std::string_view name = kTemplateFiles[i].first;
      name.remove_suffix(name.size() > 5 ? 5 : 0);
      m->emplace(std::string(name), std::string(kTemplateFiles[i].second));
    }
    return m;
  }();
  return *sources;
}

// `source` with every {{>name}} replaced by that template, itself expanded: Mustache would parse
// a partial again at every use (each row of a list), so the portal includes them once, as text.
// An include of no template, or one that includes itself, is left as it is for CheckTemplate.
std::string Expand(const std::string& source, int depth = 0) {
  std::string out;
  std::size_t from = 0;
  for (const Include& inc : IncludesOf(source)) {
    const auto it = Sources().find(inc.name);
    if (it == Sources().end() || depth > 8) continue;
    out.append(source, from, inc.at - from);
    out += Expand(it->second, depth + 1);
    from = inc.at + inc.length;
  }
  out.append(source, from, std::string::npos);
  return out;
}

kainjow::mustache::mustache Parse(const std::string& text) {
  kainjow::mustache::mustache tmpl(text);
  tmpl.set_custom_escape([](const std::string& s) { return client::HtmlEscape(s); });
  return tmpl;
}

// Each template parsed once, with its includes in place, for this thread: a parsed template is
// rendered by one thread at a time (rendering is not const), and the portal's handler threads
// are few.
kainjow::mustache::mustache& Parsed(std::string_view name) {
  thread_local std::map<std::string, kainjow::mustache::mustache, std::less<>> parsed;
  auto it = parsed.find(name);
  if (it != parsed.end()) return it->second;
  const auto source = Sources().find(name);
  if (source == Sources().end())
    throw std::logic_error("the portal has no template " + std::string(name) + ".html");
  return parsed.emplace(std::string(name), Parse(Expand(source->second))).first->second;
}

}  // namespace

std::string RenderTemplate(std::string_view name, const View& view) {
  kainjow::mustache::mustache& tmpl = Parsed(name);
  std::string page = tmpl.render(view);
  if (!tmpl.is_valid()) {
    throw std::logic_error("the template " + std::string(name) +
                           ".html does not render: " + tmpl.error_message());
  }
  return page;
}

void Optional(View& view, const std::string& key, const std::string& text) {
  if (!text.empty()) view.set(key, text);
}

std::string CheckTemplate(std::string_view name, const std::string& source) {
  const std::string file = std::string(name) + ".html";
  for (const Include& inc : IncludesOf(source)) {
    // Mustache includes nothing for a partial it cannot find; here that is a mistake.
    if (Sources().find(inc.name) == Sources().end())
      return file + ": it includes " + inc.name + ", which is no template";
    if (inc.name == name) return file + ": it includes itself";
  }
  const kainjow::mustache::mustache tmpl = Parse(Expand(source));
  if (!tmpl.is_valid()) return file + ": " + tmpl.error_message();
  return "";
}

std::string CheckTemplates() {
  for (const auto& [name, text] : Sources()) {
    if (std::string error = CheckTemplate(name, text); !error.empty()) return error;
  }
  return "";
}

}  // namespace emotion::web
