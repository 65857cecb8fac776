#include "emotion/client/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <span>

#include "emotion/client/templates.h"
#include "emotion/correction.h"

namespace emotion::client {

// client/lib/templates/*, by file name (emotion_embed_files).
extern const std::pair<std::string_view, std::string_view> kReportFiles[];
extern const std::size_t kReportFilesCount;

namespace {

constexpr const char* kPlayerColour = "#d9534f";
constexpr const char* kExpertColour = "#3b7dd8";
constexpr const char* kSeriesColours[] = {"#3b7dd8", "#f0ad4e", "#5cb85c", "#6f42c1"};
// Body segments closer than this to the expert are not named as weak.
constexpr double kNamedOffDeg = 5.0;

const TemplateSet& ReportTemplates() {
  static const auto* set =
      new TemplateSet("the report", std::span<const EmbeddedFile>(kReportFiles, kReportFilesCount));
  return *set;
}

// A figure for a person to read; a dash for none.
std::string Num(double v, int decimals = 1) {
  if (!std::isfinite(v)) return "\u2013";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// A coordinate in a chart.
std::string Coord(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

std::string MilestoneName(const ReportInput& in, std::uint32_t k) {
  if (in.routine && k >= 1 && k <= in.routine->milestones.size()) {
    return in.routine->milestones[k - 1].title;
  }
  return "segment " + std::to_string(k);
}

// The gate's tolerance for segment s when the gate let the player through within a widened one,
// or NaN when it was the routine's own.
double WidenedToleranceDeg(const ReportInput& in, const SegmentFeedback& s) {
  const bool known =
      in.routine.has_value() && s.index >= 1 && s.index <= in.routine->milestones.size();
  if (known && std::isfinite(s.gate_tolerance_deg) &&
      s.gate_tolerance_deg > in.routine->milestones[s.index - 1].gate.tolerance_deg + 1e-6) {
    return s.gate_tolerance_deg;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

// The joints that were off as the player reached the pose, in words ("left arm 12 degrees low").
std::string DeviationWords(const SegmentFeedback& s) {
  std::string words;
  for (const JointDeviation& d : s.deviations)
    words += (words.empty() ? "" : ", ") + DeviationText(d);
  return words.empty() ? "none" : words;
}

// The body segments furthest from the expert's, with their angle ("left upper arm 25°").
std::string WeakestJoints(const SegmentFeedback& s) {
  std::string worst;
  for (Segment b : s.worst_bones) {
    const double off = s.bones[Index(b)].geodesic_deg;
    if (!(off >= kNamedOffDeg)) continue;
    worst += (worst.empty() ? "" : ", ") + std::string(SegmentSpokenName(b)) + " " + Num(off, 0) +
             "\u00b0";
  }
  return worst.empty() ? "none" : worst;
}

// Grouped vertical bars on a lo..hi axis (bar_chart.svg): one group per label, one bar per series.
// `label` is what a screen reader says for the chart.
View BarChart(const std::string& id, const std::string& label,
              const std::vector<std::string>& groups,
              const std::vector<std::pair<std::string, std::vector<double>>>& series, double lo,
              double hi) {
  const double w = 860, h = 360, left = 110, bottom = 130, top = 30;
  const double plot_w = w - left - 10, plot_h = h - bottom - top;
  const std::size_t n = series.size();
  const double group_w = groups.empty() ? plot_w : plot_w / static_cast<double>(groups.size());
  const double bar_w = (group_w * 0.8) / static_cast<double>(std::max<std::size_t>(n, 1));
  auto y_of = [&](double v) {
    return top + plot_h * (1.0 - (std::clamp(v, lo, hi) - lo) / (hi - lo));
  };
  View chart;
  chart.set("id", id);
  chart.set("label", label);
  chart.set("width", Coord(w));
  chart.set("height", Coord(h));
  ViewList grid;
  for (int i = 0; i <= 4; ++i) {
    const double v = lo + (hi - lo) * i / 4.0;
    grid.push_back(ViewObject{{"x1", Coord(left)},
                              {"x2", Coord(w - 10)},
                              {"y", Coord(y_of(v))},
                              {"text_x", Coord(left - 6)},
                              {"text_y", Coord(y_of(v) + 4)},
                              {"value", Num(v, 0)}});
  }
  chart.set("grid", grid);
  ViewList group_views;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const double gx = left + group_w * static_cast<double>(g) + group_w * 0.1;
    ViewList bars;
    for (std::size_t k = 0; k < n; ++k) {
      const double v = series[k].second[g];
      if (!std::isfinite(v)) continue;
      const double y0 = y_of(std::max(lo, 0.0)), y1 = y_of(v);
      bars.push_back(ViewObject{{"x", Coord(gx + bar_w * static_cast<double>(k))},
                                {"y", Coord(std::min(y0, y1))},
                                {"bar_width", Coord(bar_w - 1)},
                                {"bar_height", Coord(std::abs(y0 - y1))},
                                {"colour", kSeriesColours[k % 4]},
                                {"title", groups[g] + ": " + series[k].first + " " + Num(v)}});
    }
    group_views.push_back(ViewObject{{"bars", bars},
                                     {"text_x", Coord(gx + group_w * 0.4)},
                                     {"text_y", Coord(h - bottom + 14)},
                                     {"name", groups[g]}});
  }
  chart.set("groups", group_views);
  ViewList legend;
  for (std::size_t k = 0; k < n; ++k) {
    const double x = left + 110.0 * static_cast<double>(k);
    legend.push_back(ViewObject{{"x", Coord(x)},
                                {"text_x", Coord(x + 14)},
                                {"colour", kSeriesColours[k % 4]},
                                {"name", series[k].first}});
  }
  chart.set("legend", legend);
  return chart;
}

// Lines over an x axis; each series has its own x values.
struct Line {
  std::string name;
  const char* colour;
  std::vector<double> x, y;
};

// Lines over an x axis (line_chart.svg). The y axis fits the data, or spans [y_lo, y_hi] when both
// are given (scores: 0 to 100).
View LineChart(const std::string& id, const std::string& label, const std::vector<Line>& lines,
               const std::string& x_unit, const std::string& y_unit,
               double y_lo = std::numeric_limits<double>::quiet_NaN(),
               double y_hi = std::numeric_limits<double>::quiet_NaN()) {
  const double w = 420, h = 220, left = 44, bottom = 34, top = 12;
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const Line& l : lines) {
    for (double v : l.x) x0 = std::min(x0, v), x1 = std::max(x1, v);
    for (double v : l.y) {
      if (std::isfinite(v)) y0 = std::min(y0, v), y1 = std::max(y1, v);
    }
  }
  if (!(x1 > x0)) x0 -= 0.5, x1 = x0 + 1;
  if (!(x1 > x0)) x0 = 0, x1 = 1;
  if (std::isfinite(y_lo) && std::isfinite(y_hi)) {
    y0 = y_lo, y1 = y_hi;
  } else {
    if (!(y1 > y0)) y0 = std::isfinite(y0) ? y0 - 1 : 0, y1 = y0 + 2;
    const double pad = (y1 - y0) * 0.08;
    y0 -= pad;
    y1 += pad;
  }
  const double pw = w - left - 10, ph = h - bottom - top;
  auto px = [&](double v) { return left + pw * (v - x0) / (x1 - x0); };
  auto py = [&](double v) { return top + ph * (1.0 - (v - y0) / (y1 - y0)); };
  View chart;
  chart.set("id", id);
  chart.set("label", label);
  chart.set("width", Coord(w));
  chart.set("height", Coord(h));
  chart.set("left", Coord(left));
  chart.set("top", Coord(top));
  chart.set("plot_width", Coord(pw));
  chart.set("plot_height", Coord(ph));
  ViewList ticks;
  for (int i = 0; i <= 2; ++i) {
    const double yv = y0 + (y1 - y0) * i / 2.0, xv = x0 + (x1 - x0) * i / 2.0;
    ticks.push_back(ViewObject{{"y_x", Coord(left - 4)},
                               {"y_y", Coord(py(yv) + 4)},
                               {"y_value", Num(yv, 0) + y_unit},
                               {"x_x", Coord(px(xv))},
                               {"x_y", Coord(h - bottom + 14)},
                               {"x_value", Num(xv, 1) + x_unit}});
  }
  chart.set("ticks", ticks);
  ViewList line_views;
  double key_x = left;
  for (const Line& l : lines) {
    std::string points;
    for (std::size_t i = 0; i < l.x.size() && i < l.y.size(); ++i) {
      if (!std::isfinite(l.y[i])) continue;
      points += Coord(px(l.x[i])) + "," + Coord(py(l.y[i])) + " ";
    }
    View line = ViewObject{{"colour", l.colour},     {"points", points},
                           {"key_x", Coord(key_x)},  {"key_x2", Coord(key_x + 14)},
                           {"key_y", Coord(h - 6)},  {"name_x", Coord(key_x + 18)},
                           {"name_y", Coord(h - 2)}, {"name", l.name}};
    // A single value would be no line at all: a dot.
    if (l.x.size() == 1 && !l.y.empty() && std::isfinite(l.y[0])) {
      line.set("dot", ViewObject{{"x", Coord(px(l.x[0]))}, {"y", Coord(py(l.y[0]))}});
    }
    line_views.push_back(line);
    key_x += 90;
  }
  chart.set("lines", line_views);
  return chart;
}

// Frame indices [first, last] of routine segment k (1-based) in a take with milestone markers.
bool SegmentFrames(const Take& t, std::uint32_t k, std::size_t& first, std::size_t& last) {
  auto at = MilestoneFrames(t);
  if (!at.ok() || t.frames.empty()) return false;
  if (at->empty()) {
    first = 0, last = t.frames.size() - 1;
    return k == 1;
  }
  if (k < 1 || k > at->size()) return false;
  first = k == 1 ? 0 : (*at)[k - 2];
  last = (*at)[k - 1];
  return last > first;
}

}  // namespace

std::vector<double> JointAngleCurve(const Take& take, std::size_t first, std::size_t last,
                                    Segment segment, const Pose& reference) {
  std::vector<double> out;
  for (std::size_t i = first; i <= last && i < take.frames.size(); ++i) {
    out.push_back(GeodesicAngleDeg(reference[Index(segment)], take.frames[i].pose[Index(segment)]));
  }
  return out;
}

const std::string& ReportCss() {
  static const std::string css(ReportTemplates().Text("report"));
  return css;
}

namespace {

View ProgressChartView(const std::string& id, const std::vector<ProgressEntry>& progress) {
  Line score{"score", kSeriesColours[0], {}, {}}, pose{"pose", kSeriesColours[1], {}, {}};
  Line timing{"timing", kSeriesColours[2], {}, {}}, smooth{"smoothness", kSeriesColours[3], {}, {}};
  for (std::size_t i = 0; i < progress.size(); ++i) {
    const double x = static_cast<double>(i + 1);
    for (Line* l : {&score, &pose, &timing, &smooth}) l->x.push_back(x);
    score.y.push_back(progress[i].score);
    pose.y.push_back(progress[i].pose);
    timing.y.push_back(progress[i].timing);
    smooth.y.push_back(progress[i].smoothness);
  }
  return LineChart(id, "The four scores of each session, 0 to 100, oldest first",
                   {score, pose, timing, smooth}, "", "", 0, 100);
}

// One row of the scores table.
View SegmentRow(const ReportInput& in, const SegmentFeedback& s) {
  View row = ViewObject{{"index", std::to_string(s.index)},
                        {"milestone", MilestoneName(in, s.index)},
                        {"score", Num(s.score, 0)},
                        {"pose", Num(s.pose.score, 0)},
                        {"off_deg", Num(s.pose.geodesic_deg)},
                        {"timing", Num(s.timing.score, 0)},
                        {"tempo", Num(s.timing.tempo_ratio, 2)},
                        {"waited_s", Num(s.timing.wait_s)},
                        {"smoothness", Num(s.smoothness.score, 0)},
                        {"weakest_joints", WeakestJoints(s)},
                        {"what_was_off", DeviationWords(s)}};
  // How the gate let the player through when it was not the plain hold: skipped, or held
  // within a widened tolerance.
  if (s.skipped) {
    row.set("skipped", View(true));
  } else if (const double widened = WidenedToleranceDeg(in, s); std::isfinite(widened)) {
    row.set("widened_deg", Num(widened, 0));
  }
  return row;
}

// Joint angle curves for the three weakest parts, each for its worst body segment.
ViewList WeakestCurves(const ReportInput& in) {
  std::vector<const SegmentFeedback*> weakest;
  for (const SegmentFeedback& s : in.feedback.segments) weakest.push_back(&s);
  std::sort(weakest.begin(), weakest.end(),
            [](const SegmentFeedback* a, const SegmentFeedback* b) { return a->score < b->score; });
  if (weakest.size() > 3) weakest.resize(3);
  const Pose reference =
      in.routine ? in.routine->start_pose
                 : (in.expert.frames.empty() ? IdentityPose() : in.expert.frames[0].pose);
  ViewList curves;
  for (const SegmentFeedback* s : weakest) {
    if (s->worst_bones.empty()) continue;
    const Segment bone = s->worst_bones.front();
    std::size_t ef = 0, el = 0, pf = 0, pl = 0;
    if (!SegmentFrames(in.expert, s->index, ef, el) ||
        !SegmentFrames(in.player, s->index, pf, pl)) {
      continue;
    }
    Line expert{"expert", kExpertColour, {}, JointAngleCurve(in.expert, ef, el, bone, reference)};
    Line player{"player", kPlayerColour, {}, JointAngleCurve(in.player, pf, pl, bone, reference)};
    for (std::size_t i = ef; i <= el; ++i)
      expert.x.push_back(in.expert.frames[i].time_s - in.expert.frames[ef].time_s);
    for (std::size_t i = pf; i <= pl; ++i)
      player.x.push_back(in.player.frames[i].time_s - in.player.frames[pf].time_s);
    const std::string bone_name(SegmentSpokenName(bone));
    curves.push_back(ViewObject{
        {"index", std::to_string(s->index)},
        {"milestone", MilestoneName(in, s->index)},
        {"bone", bone_name},
        {"chart", LineChart("curve-" + std::to_string(s->index),
                            bone_name + " angle in degrees over the part, expert and player",
                            {expert, player}, " s", "\u00b0")}});
  }
  return curves;
}

// What report_body.html shows.
View ReportView(const ReportInput& in) {
  const Feedback& fb = in.feedback;
  View view;
  ViewList cards;
  for (const auto& [title, v] :
       {std::pair{"Score", fb.overall.score}, std::pair{"Pose", fb.overall.pose_score},
        std::pair{"Timing", fb.overall.timing_score},
        std::pair{"Smoothness", fb.overall.smoothness_score}}) {
    cards.push_back(ViewObject{{"title", title}, {"value", Num(v, 0)}});
  }
  view.set("cards", cards);
  if (fb.worst_segment > 0) view.set("weakest_part", MilestoneName(in, fb.worst_segment));

  std::vector<std::string> labels;
  std::vector<double> pose, timing, smooth, combined, sparc_p, sparc_e;
  ViewList rows;
  for (const SegmentFeedback& s : fb.segments) {
    const std::string name = MilestoneName(in, s.index);
    labels.push_back(std::to_string(s.index) + " " + name.substr(0, name.find(" (")));
    pose.push_back(s.pose.score);
    timing.push_back(s.timing.score);
    smooth.push_back(s.smoothness.score);
    combined.push_back(s.score);
    sparc_p.push_back(-s.smoothness.player_sparc);
    sparc_e.push_back(-s.smoothness.expert_sparc);
    rows.push_back(SegmentRow(in, s));
  }
  view.set(
      "scores_chart",
      BarChart("scores-chart",
               "Pose, timing, smoothness and combined score of each milestone, 0 to 100", labels,
               {{"pose", pose}, {"timing", timing}, {"smoothness", smooth}, {"combined", combined}},
               0, 100));
  view.set("rows", rows);
  if (std::any_of(fb.segments.begin(), fb.segments.end(),
                  [](const SegmentFeedback& s) { return s.skipped; })) {
    view.set("any_skipped", View(true));
  }
  view.set("curves", WeakestCurves(in));

  double sparc_top = 4.0;
  for (double v : sparc_p) {
    if (std::isfinite(v)) sparc_top = std::max(sparc_top, std::ceil(v));
  }
  view.set("smoothness_chart",
           BarChart("smoothness-chart",
                    "Minus SPARC of each milestone, player and expert: lower is smoother", labels,
                    {{"player", sparc_p}, {"expert", sparc_e}}, 0, sparc_top));

  if (in.progress.size() < 2) {
    View first = ViewObject{};
    if (!in.progress.empty()) first.set("on_record", View(true));
    view.set("first_session", first);
  } else {
    view.set("progress", ViewObject{{"chart", ProgressChartView("progress-chart", in.progress)},
                                    {"count", std::to_string(in.progress.size())},
                                    {"from", in.progress.front().date},
                                    {"to", in.progress.back().date}});
  }
  return view;
}

}  // namespace

std::string ProgressChart(const std::string& id, const std::vector<ProgressEntry>& progress) {
  return ReportTemplates().Render("line_chart", ProgressChartView(id, progress));
}

std::string RenderReportBody(const ReportInput& in) {
  return ReportTemplates().Render("report_body", ReportView(in));
}

std::string RenderReportHtml(const ReportInput& in) {
  View view = ReportView(in);
  view.set("css", ReportCss());
  view.set("patient", in.patient);
  view.set("routine", in.routine ? in.routine->title : in.expert.info.routine);
  view.set("date", in.date);
  Optional(view, "take", in.session);
  return ReportTemplates().Render("report_page", view);
}

std::string CheckReportTemplates() { return ReportTemplates().CheckAll(); }

}  // namespace emotion::client
