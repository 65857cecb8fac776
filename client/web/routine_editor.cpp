#include "routine_editor.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string_view>

#include "templates.h"

namespace emotion::web {
namespace {

std::string Fixed(double v, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// Up to `decimals`, without trailing zeros: 15, 0.3, 5.25.
std::string Short(double v, int decimals) {
  std::string s = Fixed(v, decimals);
  if (s.find('.') == std::string::npos) return s;
  while (s.back() == '0') s.pop_back();
  if (s.back() == '.') s.pop_back();
  return s;
}

std::optional<double> Number(const std::string& text) {
  std::size_t a = 0, b = text.size();
  while (a < b && text[a] == ' ') ++a;
  while (b > a && text[b - 1] == ' ') --b;
  if (a == b) return std::nullopt;
  double v = 0;
  const char* first = text.data() + a;
  if (*first == '+') ++first;
  const auto [end, ec] = std::from_chars(first, text.data() + b, v);
  if (ec != std::errc() || end != text.data() + b || !std::isfinite(v)) return std::nullopt;
  return v;
}

// The form's field for milestone row k.
std::string Field(std::size_t k, const char* name) { return "m" + std::to_string(k) + "_" + name; }

// A text field with its label (templates/input.html); `id` is also its name unless `name` is
// given.
View Input(const std::string& id, const std::string& label, int size, const std::string& value,
           const std::string& name = "", const std::string& css_class = "") {
  View v = ViewObject{{"id", id},
                      {"label", label},
                      {"name", name.empty() ? id : name},
                      {"size", std::to_string(size)},
                      {"value", value}};
  Optional(v, "class", css_class);
  return v;
}

// The row fields in the form's order: the suffix of the field name, the label, the size of its
// input, and the member of EditorRow.
struct RowField {
  const char* name;
  const char* label;
  int size;
  std::string EditorRow::*member;
};
constexpr RowField kRowFields[] = {
    {"at", "At (s)", 6, &EditorRow::at_s},
    {"id", "Id", 12, &EditorRow::id},
    {"title", "Title", 20, &EditorRow::title},
    {"say", "Spoken text", 36, &EditorRow::say},
    {"praise", "Praise", 16, &EditorRow::praise},
    {"tolerance", "Tolerance (deg)", 4, &EditorRow::tolerance_deg},
    {"hold", "Hold (s)", 4, &EditorRow::gate_hold_s},
    {"assist", "Hint after (s)", 4, &EditorRow::assist_after_s},
    {"widen_step", "Widen by (deg)", 4, &EditorRow::widen_step_deg},
    {"widen_max", "Widest (deg)", 4, &EditorRow::widen_max_deg},
    {"skip", "Skip after (s)", 4, &EditorRow::skip_after_s},
};

const std::string& Get(const std::map<std::string, std::string>& fields, const std::string& name) {
  static const std::string empty;
  const auto it = fields.find(name);
  return it == fields.end() ? empty : it->second;
}

std::string WeightsText(const std::array<double, kSegmentCount>& weights) {
  std::string out;
  for (double w : weights) out += (out.empty() ? "" : ",") + Short(w, 3);
  return out;
}

// One milestone's fieldset (templates/editor_row.html); `k` "__" for the template editor.js
// copies, whose number is empty.
View RowView(const EditorRow& row, const std::string& k, const std::string& number) {
  ViewList fields;
  for (const RowField& f : kRowFields) {
    const std::string name = "m" + k + "_" + f.name;
    fields.push_back(Input(name, f.label, f.size, row.*f.member, name, f.name));
  }
  return ViewObject{{"k", k}, {"number", number}, {"fields", fields}, {"weights", row.weights}};
}

}  // namespace

EditorForm FormOf(const RoutineDraft& draft) {
  EditorForm form;
  form.id = draft.id;
  form.title = draft.title;
  form.start_s = Fixed(draft.start_s, 2);
  form.still_deg_per_s = Short(draft.stillness.still_deg_per_s, 2);
  form.min_hold_s = Short(draft.stillness.min_hold_s, 2);
  for (const PlacedMilestone& p : draft.milestones) {
    const Milestone& m = p.words;
    const GateConfig& g = m.gate;
    form.rows.push_back({Fixed(p.at_s, 2), m.id, m.title, m.instruction, m.encouragement,
                         Short(g.tolerance_deg, 2), Short(g.hold_s, 2), Short(g.assist_after_s, 2),
                         Short(g.widen_step_deg, 2), Short(g.widen_max_deg, 2),
                         Short(g.skip_after_s, 2), WeightsText(g.weights)});
  }
  return form;
}

Result<EditorForm> ReadEditorForm(const std::map<std::string, std::string>& fields) {
  EditorForm form;
  form.id = Get(fields, "id");
  form.title = Get(fields, "title");
  form.start_s = Get(fields, "start_s");
  form.still_deg_per_s = Get(fields, "still");
  form.min_hold_s = Get(fields, "min_hold");
  form.assign = Get(fields, "assign");
  // The rows are the indices of every m<k>_at, in index order, then sorted by time.
  std::vector<std::size_t> indices;
  for (const auto& [name, value] : fields) {
    if (name.size() < 5 || name[0] != 'm' || name.substr(name.size() - 3) != "_at") continue;
    std::size_t k = 0;
    const auto [end, ec] = std::from_chars(name.data() + 1, name.data() + name.size() - 3, k);
    if (ec != std::errc() || end != name.data() + name.size() - 3) continue;
    indices.push_back(k);
  }
  if (indices.size() > kMaxDraftMilestones) {
    return Status::InvalidArgument(std::to_string(indices.size()) +
                                   " milestones are more than the " +
                                   std::to_string(kMaxDraftMilestones) +
                                   " the editor takes; make a longer routine with `emotionctl "
                                   "routine author`");
  }
  std::sort(indices.begin(), indices.end());
  for (std::size_t k : indices) {
    EditorRow row;
    for (const RowField& f : kRowFields) row.*f.member = Get(fields, Field(k, f.name));
    row.weights = Get(fields, Field(k, "weights"));
    form.rows.push_back(std::move(row));
  }
  std::stable_sort(form.rows.begin(), form.rows.end(), [](const EditorRow& a, const EditorRow& b) {
    const auto ta = Number(a.at_s), tb = Number(b.at_s);
    if (ta && tb) return *ta < *tb;
    return ta.has_value() && !tb.has_value();
  });
  return form;
}

Result<RoutineDraft> DraftFromForm(const EditorForm& form) {
  RoutineDraft draft;
  draft.id = form.id;
  draft.title = form.title;
  auto stillness = ReadStillness(form.still_deg_per_s, form.min_hold_s);
  if (!stillness.ok()) return stillness.status();
  draft.stillness = *stillness;
  const auto start = Number(form.start_s);
  if (!start) {
    return Status::InvalidArgument("the start pose's time '" + form.start_s.substr(0, 24) +
                                   "' is not a number of seconds");
  }
  draft.start_s = *start;
  for (std::size_t k = 0; k < form.rows.size(); ++k) {
    const EditorRow& row = form.rows[k];
    const std::string who = "milestone " + std::to_string(k + 1);
    PlacedMilestone placed;
    Milestone& m = placed.words;
    m.id = row.id;
    m.title = row.title;
    m.instruction = row.say;
    m.encouragement = row.praise;
    GateConfig& g = m.gate;
    const std::pair<const char*, double*> numbers[] = {{"at", &placed.at_s},
                                                       {"tolerance", &g.tolerance_deg},
                                                       {"hold", &g.hold_s},
                                                       {"assist", &g.assist_after_s},
                                                       {"widen_step", &g.widen_step_deg},
                                                       {"widen_max", &g.widen_max_deg},
                                                       {"skip", &g.skip_after_s}};
    for (const auto& number : numbers) {
      const std::string_view name = number.first;
      double* target = number.second;
      const RowField& f = *std::find_if(std::begin(kRowFields), std::end(kRowFields),
                                        [&](const RowField& r) { return r.name == name; });
      const std::string& text = row.*f.member;
      const auto v = Number(text);
      if (!v) {
        return Status::InvalidArgument(who + ": " + f.label + " '" + text.substr(0, 24) +
                                       "' is not a number");
      }
      *target = *v;
    }
    std::size_t at = 0, s = 0;
    for (; s < kSegmentCount && at <= row.weights.size(); ++s) {
      const std::size_t comma = std::min(row.weights.find(',', at), row.weights.size());
      const auto w = Number(row.weights.substr(at, comma - at));
      if (!w) break;
      g.weights[s] = *w;
      at = comma + 1;
    }
    if (s != kSegmentCount || at != row.weights.size() + 1) {
      return Status::InvalidArgument(who + ": the gate's weights must be ten numbers");
    }
    draft.milestones.push_back(std::move(placed));
  }
  return draft;
}

Result<StillnessOptions> ReadStillness(const std::string& still, const std::string& min_hold) {
  StillnessOptions o;
  if (!still.empty()) {
    const auto v = Number(still);
    if (!v || *v <= 0 || *v > 360) {
      return Status::InvalidArgument("the stillness threshold '" + still.substr(0, 24) +
                                     "' must be a number of degrees a second above 0, at most 360");
    }
    o.still_deg_per_s = *v;
  }
  if (!min_hold.empty()) {
    const auto v = Number(min_hold);
    if (!v || *v < 0 || *v > 60) {
      return Status::InvalidArgument("the shortest hold '" + min_hold.substr(0, 24) +
                                     "' must be a number of seconds from 0 to 60");
    }
    o.min_hold_s = *v;
  }
  return o;
}

View EditorView(const EditorPage& page) {
  const std::string sid = std::to_string(page.session_id);
  View view;
  view.set("session_id", sid);
  view.set("action", "/sessions/" + sid + "/routine");
  view.set("heading", page.heading);
  view.set("duration_s", Fixed(page.duration_s, 1));
  view.set("cursor_max", Fixed(page.duration_s, 2));
  Optional(view, "error", page.error);
  Optional(view, "notice", page.notice);
  view.set("has_notes", !page.notes.empty());
  view.set("notes", ViewList(page.notes.begin(), page.notes.end()));

  // The proposal: which routine the recording is like, and when the body counts as still.
  ViewList routines;
  for (const auto& [id, title] : page.routines)
    routines.push_back(ViewObject{{"id", id}, {"title", title}, {"selected", id == page.like}});
  view.set("routines", routines);
  view.set("stillness",
           ViewList{Input("still", "Still below (deg/s)", 4, page.form.still_deg_per_s),
                    Input("min_hold", "For at least (s)", 4, page.form.min_hold_s)});

  // The routine: its fields, a fieldset per milestone, and the empty one editor.js copies.
  view.set("like", page.like);
  view.set("still", page.form.still_deg_per_s);
  view.set("min_hold", page.form.min_hold_s);
  view.set("top", ViewList{Input("routine-id", "Id", 20, page.form.id, "id"),
                           Input("routine-title", "Title", 30, page.form.title, "title"),
                           Input("start_s", "Start pose at (s)", 6, page.form.start_s)});
  ViewList rows;
  for (std::size_t k = 0; k < page.form.rows.size(); ++k)
    rows.push_back(RowView(page.form.rows[k], std::to_string(k), std::to_string(k + 1)));
  view.set("rows", rows);
  EditorRow fresh;
  const GateConfig defaults;
  fresh.tolerance_deg = Short(defaults.tolerance_deg, 2);
  fresh.gate_hold_s = Short(defaults.hold_s, 2);
  fresh.assist_after_s = Short(defaults.assist_after_s, 2);
  fresh.widen_step_deg = Short(defaults.widen_step_deg, 2);
  fresh.widen_max_deg = Short(defaults.widen_max_deg, 2);
  fresh.skip_after_s = Short(defaults.skip_after_s, 2);
  fresh.weights = WeightsText(page.worn_weights);
  view.set("fresh", RowView(fresh, "__", ""));
  ViewList patients;
  for (const auto& [id, name] : page.patients) {
    const std::string v = std::to_string(id);
    patients.push_back(ViewObject{{"id", v}, {"name", name}, {"selected", v == page.form.assign}});
  }
  view.set("patients", patients);
  return view;
}

std::string TimelineJson(const Take& take, const StillnessOptions& stillness,
                         const BodyDimensions& body) {
  const std::size_t n = take.frames.size();
  const std::size_t step =
      std::max<std::size_t>(1, (n + kMaxTimelineFrames - 1) / kMaxTimelineFrames);
  std::vector<std::size_t> picked;
  for (std::size_t i = 0; i < n; i += step) picked.push_back(i);
  if (n > 0 && picked.back() != n - 1) picked.back() = n - 1;
  const std::vector<double> speeds = BodySpeedsDegPerS(take, stillness.window_s);
  std::string times = "[", points = "[", speed = "[";
  for (std::size_t i : picked) {
    const bool first = times.size() == 1;
    if (!first) {
      times += ',';
      points += ',';
      speed += ',';
    }
    times += Fixed(take.frames[i].time_s, 3);
    speed += Fixed(std::min(speeds[i], 9999.0), 0);
    const Pose global = ToGlobal(take.frames[i].pose);
    const BodyPoints p = ForwardKinematics(global, body, GroundedRoot(global, body));
    points += '[';
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      for (const Vec3* v : {&p.proximal[s], &p.distal[s]}) {
        for (double c : {v->x, v->y, v->z}) {
          if (points.back() != '[') points += ',';
          points += Fixed(std::isfinite(c) ? c * 1000.0 : 0.0, 0);
        }
      }
    }
    points += ']';
  }
  std::string worn = "[";
  for (Segment s : kAllSegments)
    worn += std::string(worn.size() > 1 ? "," : "") + (take.info.worn.Has(s) ? "true" : "false");
  std::string holds = "[";
  for (const Hold& hold : FindHolds(take, speeds, stillness)) {
    holds += std::string(holds.size() > 1 ? "," : "") + "[" + Fixed(hold.from_s, 3) + "," +
             Fixed(hold.to_s, 3) + "]";
  }
  return "{\"times\":" + times + "],\"points\":" + points + "],\"speeds\":" + speed +
         "],\"worn\":" + worn + "],\"holds\":" + holds + "]}";
}

}  // namespace emotion::web
