#include "emotion/client/templates.h"

#include <stdexcept>
#include <vector>

namespace emotion::client {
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

kainjow::mustache::mustache Parse(const std::string& text) {
  kainjow::mustache::mustache tmpl(text);
  tmpl.set_custom_escape([](const std::string& s) { return HtmlEscape(s); });
  return tmpl;
}

}  // namespace

TemplateSet::TemplateSet(std::string what, std::span<const EmbeddedFile> files)
    : what_(std::move(what)) {
  for (const auto& [file, text] : files) {
    const std::size_t dot = file.find('.');
    sources_.emplace(std::string(file.substr(0, dot)),
                     Source{std::string(file), std::string(text)});
  }
}

// `source` with every {{>name}} replaced by that template, itself expanded: Mustache would parse
// a partial again at every use (each row of a list), so includes go in once, as text. An include
// of no template, or one that includes itself, is left as it is for Check.
std::string TemplateSet::Expand(const std::string& source, int depth) const {
  std::string out;
  std::size_t from = 0;
  for (const Include& inc : IncludesOf(source)) {
    const auto it = sources_.find(inc.name);
    if (it == sources_.end() || depth > 8) continue;
    out.append(source, from, inc.at - from);
    out += Expand(it->second.text, depth + 1);
    from = inc.at + inc.length;
  }
  out.append(source, from, std::string::npos);
  return out;
}

// Each template parsed once, with its includes in place, for this thread: a parsed template is
// rendered by one thread at a time (rendering is not const), and the threads that render are few.
kainjow::mustache::mustache& TemplateSet::Parsed(std::string_view name) const {
  thread_local std::map<std::pair<const TemplateSet*, std::string>, kainjow::mustache::mustache>
      parsed;
  std::pair<const TemplateSet*, std::string> key{this, std::string(name)};
  auto it = parsed.find(key);
  if (it != parsed.end()) return it->second;
  const auto source = sources_.find(name);
  if (source == sources_.end())
    throw std::logic_error(what_ + " has no template " + std::string(name));
  return parsed.emplace(std::move(key), Parse(Expand(source->second.text, 0))).first->second;
}

std::string TemplateSet::Render(std::string_view name, const View& view) const {
  kainjow::mustache::mustache& tmpl = Parsed(name);
  std::string page = tmpl.render(view);
  if (!tmpl.is_valid()) {
    throw std::logic_error(what_ + "'s template " + std::string(name) +
                           " does not render: " + tmpl.error_message());
  }
  return page;
}

std::string_view TemplateSet::Text(std::string_view name) const {
  const auto it = sources_.find(name);
  return it == sources_.end() ? std::string_view() : std::string_view(it->second.text);
}

std::string TemplateSet::Check(std::string_view file, const std::string& source) const {
  const std::string_view name = file.substr(0, file.find('.'));
  for (const Include& inc : IncludesOf(source)) {
    // Mustache includes nothing for a partial it cannot find; here that is a mistake.
    if (sources_.find(inc.name) == sources_.end())
      return std::string(file) + ": it includes " + inc.name + ", which is no template";
    if (inc.name == name) return std::string(file) + ": it includes itself";
  }
  const kainjow::mustache::mustache tmpl = Parse(Expand(source, 0));
  if (!tmpl.is_valid()) return std::string(file) + ": " + tmpl.error_message();
  return "";
}

std::string TemplateSet::CheckAll() const {
  for (const auto& [name, source] : sources_) {
    if (std::string error = Check(source.file, source.text); !error.empty()) return error;
  }
  return "";
}

void Optional(View& view, const std::string& key, const std::string& text) {
  if (!text.empty()) view.set(key, text);
}

std::string HtmlEscape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace emotion::client
