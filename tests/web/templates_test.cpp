// The portal's page templates (client/web/templates.h): every compiled-in one parses and includes
// only templates there are, a value is escaped unless the template asks for markup, a broken
// template or a missing include is named, and the layout and the pages put a view's text where it
// belongs.
#include "templates.h"

#include <catch2/catch.hpp>
#include <stdexcept>
#include <string>

#include "routine_editor.h"

namespace emotion::testing {
namespace {

using web::RenderTemplate;
using web::View;
using web::ViewList;
using web::ViewObject;

std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST_CASE("templates: every compiled-in template parses and includes only templates", "[web]") {
  CHECK(web::CheckTemplates() == "");
  // The check finds what Mustache itself would pass over in silence.
  CHECK(web::CheckTemplate("broken", "<p>{{#open}}never closed</p>") != "");
  CHECK(web::CheckTemplate("broken", "<p>{{#open}}never closed</p>").rfind("broken.html: ", 0) ==
        0);
  CHECK(web::CheckTemplate("lost", "<p>{{>sparkles}}</p>") ==
        "lost.html: it includes sparkles, which is no template");
  CHECK(web::CheckTemplate("fine", "<p>{{> csrf }}</p>") == "");
}

TEST_CASE("templates: a value is escaped unless the template asks for markup", "[web]") {
  const std::string hostile = "<script>alert('x')</script> & \"more\"";
  const std::string page =
      RenderTemplate("error", ViewObject{{"heading", "Bad request"}, {"message", hostile}});
  CHECK(page.find("<script>") == std::string::npos);
  CHECK(page.find("&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt; &amp; &quot;more&quot;") !=
        std::string::npos);
  // The layout writes `main` as it is: the page's own markup, made by a template.
  View layout;
  layout.set("title", hostile);
  layout.set("main", page);
  layout.set("scripts", ViewList{"body.js"});
  const std::string whole = RenderTemplate("layout", layout);
  CHECK(whole.find("<title>&lt;script&gt;") != std::string::npos);
  CHECK(whole.find("<p class=\"error\" role=\"alert\">&lt;script&gt;") != std::string::npos);
  CHECK(whole.find("<script src=\"/static/body.js\" defer></script>") != std::string::npos);
  CHECK(Count(whole, "<script") == 1);
}

TEST_CASE("templates: the layout's header follows who is signed in", "[web]") {
  auto with_user = [](bool staff, bool admin) {
    View layout;
    layout.set("title", "T");
    layout.set("main", "<p>x</p>");
    layout.set("csrf", "token<1>");
    layout.set("user", ViewObject{{"id", "7"},
                                  {"name", "Pat <b>"},
                                  {"role", admin   ? "admin"
                                           : staff ? "therapist"
                                                   : "player"},
                                  {"staff", staff},
                                  {"admin", admin}});
    return RenderTemplate("layout", layout);
  };
  const std::string player = with_user(false, false);
  CHECK(player.find("<a href=\"/patients/7\">My sessions</a>") != std::string::npos);
  CHECK(player.find("href=\"/admin\"") == std::string::npos);
  CHECK(player.find("Pat &lt;b&gt; (player)") != std::string::npos);
  CHECK(player.find("name=\"csrf\" value=\"token&lt;1&gt;\"") != std::string::npos);
  const std::string admin = with_user(true, true);
  CHECK(admin.find("<a href=\"/patients\">Patients</a>") != std::string::npos);
  CHECK(admin.find("<a href=\"/admin\">Admin</a>") != std::string::npos);
  CHECK(admin.find("My sessions") == std::string::npos);
  View nobody;
  nobody.set("title", "Sign in");
  nobody.set("main", "");
  const std::string signed_out = RenderTemplate("layout", nobody);
  CHECK(signed_out.find("<nav") == std::string::npos);
  CHECK(signed_out.find("Sign out") == std::string::npos);
}

TEST_CASE("templates: an unknown template is the program's mistake, said so", "[web]") {
  CHECK_THROWS_WITH(RenderTemplate("no-such-page", View()),
                    "the portal has no template no-such-page");
}

TEST_CASE("templates: the routine editor's rows, its empty row and what was typed", "[web]") {
  web::EditorPage page;
  page.session_id = 12;
  page.heading = "A session of <b>sun</b>";
  page.duration_s = 42.26;
  page.like = "sun-salutation";
  page.routines = {{"sun-salutation", "Sun salutation"}, {"other", "Other"}};
  page.patients = {{5, "Pat"}, {6, "Quinn"}};
  page.form.id = "from-session-12";
  page.form.assign = "6";
  page.form.rows.resize(3);
  page.form.rows[1].title = "Mountain \"pose\"";
  View view = web::EditorView(page);
  view.set("csrf", "c");
  const std::string html = RenderTemplate("editor", view);
  // Three rows and the one editor.js copies, each with its eleven fields and weights.
  CHECK(Count(html, "<fieldset class=\"milestone\">") == 4);
  CHECK(Count(html, "class=\"weights\"") == 4);
  CHECK(html.find("name=\"m2_skip\"") != std::string::npos);
  CHECK(html.find("name=\"m___at\"") != std::string::npos);
  CHECK(html.find("name=\"m3_at\"") == std::string::npos);
  CHECK(html.find("value=\"Mountain &quot;pose&quot;\"") != std::string::npos);
  CHECK(html.find("A session of &lt;b&gt;sun&lt;/b&gt; &middot; 42.3 s") != std::string::npos);
  CHECK(html.find("max=\"42.26\"") != std::string::npos);
  CHECK(html.find("<option value=\"sun-salutation\" selected>") != std::string::npos);
  CHECK(html.find("<option value=\"other\">") != std::string::npos);
  CHECK(html.find("<option value=\"6\" selected>Quinn</option>") != std::string::npos);
  CHECK(html.find("<option value=\"5\">Pat</option>") != std::string::npos);
  CHECK(html.find("id=\"editor-error\"") == std::string::npos);
  page.error = "milestone 2: no <good>";
  const std::string with_error = RenderTemplate("editor", web::EditorView(page));
  CHECK(with_error.find("id=\"editor-error\">milestone 2: no &lt;good&gt;</p>") !=
        std::string::npos);
}

}  // namespace
}  // namespace emotion::testing
