// Pages from templates in real files: Mustache (https://mustache.github.io/mustache.5.html,
// through Debian's libkainjow-mustache-dev) over a set of files compiled into the program
// (emotion_embed_files in the top CMakeLists.txt). The shared report's set is
// client/lib/templates/, the portal's client/web/templates/. Whoever renders gathers what the page
// shows into a View and hands it to its template; the template alone holds the markup.
//
// Escaping is by default: {{name}} is written through HtmlEscape, in text and attributes alike,
// and only {{{name}}} writes text as it is, which a view holds only for markup the program made
// itself from a template, never for anything a user or the server typed. {{>name}} includes the
// template `name` of the same set, put in as text when a thread first renders a template, which
// it then keeps parsed. A section over text or `true` shows once, over a list once per item, and
// not at all over a list that is empty, `false` or a name the view does not have: optional text
// is left out of the view when it is empty (Optional below), since empty text counts as present.
#pragma once

#include <cstddef>
#include <kainjow/mustache.hpp>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <utility>

namespace emotion::client {

using View = kainjow::mustache::data;
using ViewList = kainjow::mustache::list;
using ViewObject = kainjow::mustache::object;

// A file compiled in by emotion_embed_files: its name and its text.
using EmbeddedFile = std::pair<std::string_view, std::string_view>;

class TemplateSet {
 public:
  // `what` names the set in errors ("the portal"); a template's name is its file's name without
  // the extension ("patient" for patient.html, "bar_chart" for bar_chart.svg).
  TemplateSet(std::string what, std::span<const EmbeddedFile> files);
  TemplateSet(const TemplateSet&) = delete;
  TemplateSet& operator=(const TemplateSet&) = delete;

  // The template `name` made from `view`. Throws std::logic_error for a name that is no template
  // or a template that does not render: both are the program's own mistakes, which Check and the
  // tests find first.
  std::string Render(std::string_view name, const View& view) const;
  // The file's text as it is (a style sheet kept with the templates), or empty for no such file.
  std::string_view Text(std::string_view name) const;

  // What is wrong with `source` as the template `file` of this set ("patient.html: Unclosed
  // section ...", or "patient.html: it includes sparkles, which is no template"), or empty when
  // it parses and includes only templates there are.
  std::string Check(std::string_view file, const std::string& source) const;
  // Check for every template of the set: the first error, or empty.
  std::string CheckAll() const;

 private:
  struct Source {
    std::string file, text;
  };
  std::string Expand(const std::string& source, int depth) const;
  kainjow::mustache::mustache& Parsed(std::string_view name) const;

  std::string what_;
  std::map<std::string, Source, std::less<>> sources_;  // by name
};

// Sets `key` to `text` unless `text` is empty, so {{#key}} shows only for text there is.
void Optional(View& view, const std::string& key, const std::string& text);

// Escapes &, <, >, " and ' for HTML (and SVG) text and attributes.
std::string HtmlEscape(std::string_view text);

}  // namespace emotion::client
