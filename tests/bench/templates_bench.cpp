// The portal's page templates (client/web/templates.h, docs/benchmarks.md, "Page templates"): the
// patient list of N patients and the routine editor of 12 milestones made from their views,
// against the floor of writing the same page with no template at all: escaping each value of the
// view and appending it, with the markup between, to one string the size of the page.
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "emotion/client/templates.h"
#include "routine_editor.h"
#include "templates.h"

namespace {

using emotion::web::View;
using emotion::web::ViewList;
using emotion::web::ViewObject;

struct PatientText {
  std::string id, shown_as, name, last, this_week, points, latest;
};

std::vector<PatientText> Patients(int n) {
  std::vector<PatientText> out;
  out.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    out.push_back({std::to_string(100 + i), "Patient O'Neil " + std::to_string(i),
                   "patient-" + std::to_string(i), "2026-12-24 10:00, finished", "3",
                   "2.0,10.5 60.0,8.2 118.0,4.0", "87"});
  }
  return out;
}

View PatientsView(const std::vector<PatientText>& patients) {
  ViewList rows;
  rows.reserve(patients.size());
  for (const PatientText& p : patients) {
    rows.emplace_back(ViewObject{
        {"id", p.id},
        {"shown_as", p.shown_as},
        {"name", p.name},
        {"last", p.last},
        {"this_week", p.this_week},
        {"spark", ViewObject{{"points", p.points}, {"count", "3"}, {"latest", p.latest}}}});
  }
  View view;
  view.set("any", !rows.empty());
  view.set("patients", rows);
  view.set("csrf", "0123456789abcdef0123456789abcdef");
  return view;
}

void BM_PatientList(benchmark::State& state) {
  const auto patients = Patients(static_cast<int>(state.range(0)));
  std::size_t bytes = 0;
  for (auto _ : state) {
    const std::string page = emotion::web::RenderTemplate("patients", PatientsView(patients));
    bytes = page.size();
    benchmark::DoNotOptimize(page.data());
  }
  state.counters["page_bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_PatientList)->Arg(20)->Arg(200);

// The same, the view made once: what the template itself costs.
void BM_PatientListRenderOnly(benchmark::State& state) {
  const View view = PatientsView(Patients(static_cast<int>(state.range(0))));
  for (auto _ : state) {
    const std::string page = emotion::web::RenderTemplate("patients", view);
    benchmark::DoNotOptimize(page.data());
  }
}
BENCHMARK(BM_PatientListRenderOnly)->Arg(20)->Arg(200);

// The floor: the same values escaped and appended, with the markup as one literal per row.
void BM_PatientListFloor(benchmark::State& state) {
  const auto patients = Patients(static_cast<int>(state.range(0)));
  using emotion::client::HtmlEscape;
  for (auto _ : state) {
    std::string page;
    page.reserve(512 + 420 * patients.size());
    page += "<h1>Your patients</h1><form method=\"get\" action=\"/patients\" role=\"search\">";
    for (const PatientText& p : patients) {
      page += "<tr><td><a href=\"/patients/";
      page += HtmlEscape(p.id);
      page += "\">";
      page += HtmlEscape(p.shown_as);
      page += "</a> <span class=\"muted\">";
      page += HtmlEscape(p.name);
      page += "</span></td><td>";
      page += HtmlEscape(p.last);
      page += "</td><td>";
      page += HtmlEscape(p.this_week);
      page +=
          "</td><td><svg class=\"spark\" viewBox=\"0 0 120 28\" role=\"img\" aria-label=\"overall "
          "score of the last ";
      page += "3 sessions, latest ";
      page += HtmlEscape(p.latest);
      page +=
          "\"><polyline class=\"curve\" fill=\"none\" stroke=\"#0b5cad\" stroke-width=\"2\" "
          "points=\"";
      page += HtmlEscape(p.points);
      page += "\"/></svg></td></tr>\n";
    }
    page += "</tbody></table>";
    benchmark::DoNotOptimize(page.data());
  }
}
BENCHMARK(BM_PatientListFloor)->Arg(20)->Arg(200);

void BM_RoutineEditor(benchmark::State& state) {
  emotion::web::EditorPage page;
  page.session_id = 7;
  page.heading = "A session of sun-salutation, 2026-12-24 10:00 UTC, 7515 frames";
  page.duration_s = 75.1;
  page.routines = {{"sun-salutation", "Sun salutation (Surya Namaskar)"}};
  page.patients = {{5, "Pat"}, {6, "Quinn"}};
  page.form.rows.resize(12);
  for (auto& row : page.form.rows) {
    row.at_s = "12.23";
    row.id = "raised-arms";
    row.title = "Raised arms pose (Hasta Uttanasana)";
    row.say = "Breathe in and raise your arms over your head";
    row.tolerance_deg = "15";
    row.weights = "1,1,1,1,1,1,1,1,1,1";
  }
  std::size_t bytes = 0;
  for (auto _ : state) {
    View view = emotion::web::EditorView(page);
    view.set("csrf", "0123456789abcdef0123456789abcdef");
    const std::string html = emotion::web::RenderTemplate("editor", view);
    bytes = html.size();
    benchmark::DoNotOptimize(html.data());
  }
  state.counters["page_bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_RoutineEditor);

}  // namespace

BENCHMARK_MAIN();
