// The portal's pages as templates: client/web/templates/<name>.html, rendered by the clients'
// library's TemplateSet (emotion/client/templates.h says how: Mustache, escaping by default,
// includes). A handler gathers what the page shows into a View and hands it to its template; the
// template alone holds the markup.
#pragma once

#include <string>
#include <string_view>

#include "emotion/client/templates.h"

namespace emotion::web {

using View = client::View;
using ViewList = client::ViewList;
using ViewObject = client::ViewObject;
using client::Optional;

// The portal's templates.
const client::TemplateSet& PortalTemplates();

// The page `name` (without ".html") made from `view` (TemplateSet::Render).
std::string RenderTemplate(std::string_view name, const View& view);

// What is wrong with `source` as the portal's template `name` (TemplateSet::Check), or empty.
std::string CheckTemplate(std::string_view name, const std::string& source);
// Every template of the portal's: the first error, or empty. The portal calls it as it starts.
std::string CheckTemplates();

}  // namespace emotion::web
