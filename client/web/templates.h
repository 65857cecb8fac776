// The portal's pages as templates: client/web/templates/<name>.html, Mustache
// (https://mustache.github.io/mustache.5.html, through Debian's libkainjow-mustache-dev), compiled
// in as the static files are (assets.h). A handler gathers what the page shows into a View and
// hands it to its template; the template alone holds the markup.
//
// Escaping is by default: {{name}} is written through client::HtmlEscape, and only {{{name}}}
// writes text as it is, which a view holds only for markup the portal made itself (a report, a
// chart), never for anything a user or the server typed. {{>name}} includes the template `name`,
// put in as text when a thread first renders a template, which it then keeps parsed.
// A section over text or `true` shows once, over a list once per item, and not at all over a
// list that is empty, `false` or a name the view does not have: optional text is left out of the
// view when it is empty (Optional below), since empty text counts as present.
#pragma once

#include <kainjow/mustache.hpp>
#include <string>
#include <string_view>

namespace emotion::web {

using View = kainjow::mustache::data;
using ViewList = kainjow::mustache::list;
using ViewObject = kainjow::mustache::object;

// The page `name` (without ".html") made from `view`. Throws std::logic_error for a name that
// is no template or a template that does not render: both are the program's own mistakes, which
// CheckTemplates and the portal's tests find first.
std::string RenderTemplate(std::string_view name, const View& view);

// Sets `key` to `text` unless `text` is empty, so {{#key}} shows only for text there is.
void Optional(View& view, const std::string& key, const std::string& text);

// What is wrong with the template `name` of `source` ("patient.html: Unclosed section ...", or
// "patient.html: it includes sparkles, which is no template"), or empty when it parses and
// includes only templates there are.
std::string CheckTemplate(std::string_view name, const std::string& source);
// CheckTemplate for every compiled-in template: the first error, or empty. The portal calls it as
// it starts.
std::string CheckTemplates();

}  // namespace emotion::web
