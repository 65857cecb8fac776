#include "emotion/client/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "emotion/correction.h"

namespace emotion::client {
namespace {

constexpr const char* kPlayerColour = "#d9534f";
constexpr const char* kExpertColour = "#3b7dd8";
constexpr const char* kSeriesColours[] = {"#3b7dd8", "#f0ad4e", "#5cb85c", "#6f42c1"};
// Body segments closer than this to the expert are not named as weak.
constexpr double kNamedOffDeg = 5.0;

std::string Num(double v, int decimals = 1) {
  if (!std::isfinite(v)) return "&ndash;";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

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

// The first cell of a segment's row: its milestone pose, and how the gate let the player through
// when it was not the plain hold: skipped, or held within a widened tolerance.
std::string SegmentNameCell(const ReportInput& in, const SegmentFeedback& s) {
  std::string cell = std::to_string(s.index) + ". " + HtmlEscape(MilestoneName(in, s.index));
  if (s.skipped) return cell + " <span class=\"skipped\">skipped</span>";
  const bool known =
      in.routine.has_value() && s.index >= 1 && s.index <= in.routine->milestones.size();
  if (known && std::isfinite(s.gate_tolerance_deg) &&
      s.gate_tolerance_deg > in.routine->milestones[s.index - 1].gate.tolerance_deg + 1e-6) {
    cell += " <span class=\"widened\">held within " + Num(s.gate_tolerance_deg, 0) + "&deg;</span>";
  }
  return cell;
}

// The joints that were off as the player reached the pose, in words ("left arm 12 degrees low").
std::string DeviationWords(const SegmentFeedback& s) {
  std::string words;
  for (const JointDeviation& d : s.deviations) {
    words += (words.empty() ? "" : ", ") + HtmlEscape(DeviationText(d));
  }
  return words.empty() ? "none" : words;
}

// Grouped vertical bars on a 0..100 axis: one group per label, one bar per series.
// `name` is what a screen reader says for the chart.
std::string BarChart(const std::string& id, const std::string& name,
                     const std::vector<std::string>& labels,
                     const std::vector<std::pair<std::string, std::vector<double>>>& series,
                     double lo, double hi, const std::string& unit) {
  const double w = 860, h = 360, left = 110, bottom = 130, top = 30;
  const double plot_w = w - left - 10, plot_h = h - bottom - top;
  const std::size_t groups = labels.size(), n = series.size();
  const double group_w = groups ? plot_w / static_cast<double>(groups) : plot_w;
  const double bar_w = (group_w * 0.8) / static_cast<double>(std::max<std::size_t>(n, 1));
  auto y_of = [&](double v) {
    return top + plot_h * (1.0 - (std::clamp(v, lo, hi) - lo) / (hi - lo));
  };
  std::string s = "<svg id=\"" + id + "\" class=\"chart\" viewBox=\"0 0 " + Coord(w) + " " +
                  Coord(h) + "\" xmlns=\"http://www.w3.org/2000/svg\" role=\"img\" aria-label=\"" +
                  HtmlEscape(name) + "\">";
  for (int i = 0; i <= 4; ++i) {
    const double v = lo + (hi - lo) * i / 4.0;
    s += "<line x1=\"" + Coord(left) + "\" x2=\"" + Coord(w - 10) + "\" y1=\"" + Coord(y_of(v)) +
         "\" y2=\"" + Coord(y_of(v)) + "\" stroke=\"#ddd\"/>";
    s += "<text x=\"" + Coord(left - 6) + "\" y=\"" + Coord(y_of(v) + 4) +
         "\" text-anchor=\"end\" font-size=\"11\">" + Num(v, 0) + unit + "</text>";
  }
  for (std::size_t g = 0; g < groups; ++g) {
    const double gx = left + group_w * static_cast<double>(g) + group_w * 0.1;
    for (std::size_t k = 0; k < n; ++k) {
      const double v = series[k].second[g];
      if (!std::isfinite(v)) continue;
      const double y0 = y_of(std::max(lo, 0.0)), y1 = y_of(v);
      s += "<rect class=\"bar\" x=\"" + Coord(gx + bar_w * static_cast<double>(k)) + "\" y=\"" +
           Coord(std::min(y0, y1)) + "\" width=\"" + Coord(bar_w - 1) + "\" height=\"" +
           Coord(std::abs(y0 - y1)) + "\" fill=\"" + kSeriesColours[k % 4] + "\"><title>" +
           HtmlEscape(labels[g] + ": " + series[k].first + " ") + Num(v) + "</title></rect>";
    }
    s += "<text x=\"" + Coord(gx + group_w * 0.4) + "\" y=\"" + Coord(h - bottom + 14) +
         "\" text-anchor=\"end\" font-size=\"11\" transform=\"rotate(-35 " +
         Coord(gx + group_w * 0.4) + " " + Coord(h - bottom + 14) + ")\">" + HtmlEscape(labels[g]) +
         "</text>";
  }
  double lx = left;
  for (std::size_t k = 0; k < n; ++k) {
    s += "<rect x=\"" + Coord(lx) + "\" y=\"4\" width=\"10\" height=\"10\" fill=\"" +
         kSeriesColours[k % 4] + "\"/><text x=\"" + Coord(lx + 14) + "\" y=\"13\"" +
         " font-size=\"11\">" + HtmlEscape(series[k].first) + "</text>";
    lx += 110;
  }
  return s + "</svg>";
}

// Lines over an x axis; each series has its own x values.
struct Line {
  std::string name;
  const char* colour;
  std::vector<double> x, y;
};

// The y axis fits the data, or spans [y_lo, y_hi] when both are given (scores: 0 to 100).
std::string LineChart(const std::string& id, const std::string& name,
                      const std::vector<Line>& lines, const std::string& x_unit,
                      const std::string& y_unit,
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
  std::string s = "<svg id=\"" + id + "\" class=\"chart\" viewBox=\"0 0 " + Coord(w) + " " +
                  Coord(h) + "\" xmlns=\"http://www.w3.org/2000/svg\" role=\"img\" aria-label=\"" +
                  HtmlEscape(name) + "\">";
  s += "<rect x=\"" + Coord(left) + "\" y=\"" + Coord(top) + "\" width=\"" + Coord(pw) +
       "\" height=\"" + Coord(ph) + "\" fill=\"none\" stroke=\"#ccc\"/>";
  for (int i = 0; i <= 2; ++i) {
    const double yv = y0 + (y1 - y0) * i / 2.0, xv = x0 + (x1 - x0) * i / 2.0;
    s += "<text x=\"" + Coord(left - 4) + "\" y=\"" + Coord(py(yv) + 4) +
         "\" text-anchor=\"end\" font-size=\"10\">" + Num(yv, 0) + y_unit + "</text>";
    s += "<text x=\"" + Coord(px(xv)) + "\" y=\"" + Coord(h - bottom + 14) +
         "\" text-anchor=\"middle\" font-size=\"10\">" + Num(xv, 1) + x_unit + "</text>";
  }
  double lx = left;
  for (const Line& l : lines) {
    std::string pts;
    for (std::size_t i = 0; i < l.x.size() && i < l.y.size(); ++i) {
      if (!std::isfinite(l.y[i])) continue;
      pts += Coord(px(l.x[i])) + "," + Coord(py(l.y[i])) + " ";
    }
    s += "<polyline class=\"curve\" fill=\"none\" stroke-width=\"2\" stroke=\"" +
         std::string(l.colour) + "\" points=\"" + pts + "\"/>";
    // A single value would be no line at all: a dot.
    if (l.x.size() == 1 && !l.y.empty() && std::isfinite(l.y[0])) {
      s += "<circle cx=\"" + Coord(px(l.x[0])) + "\" cy=\"" + Coord(py(l.y[0])) +
           "\" r=\"3\" fill=\"" + std::string(l.colour) + "\"/>";
    }
    s += "<line x1=\"" + Coord(lx) + "\" x2=\"" + Coord(lx + 14) + "\" y1=\"" + Coord(h - 6) +
         "\" y2=\"" + Coord(h - 6) + "\" stroke=\"" + l.colour +
         "\" stroke-width=\"2\"/><text x=\"" + Coord(lx + 18) + "\" y=\"" + Coord(h - 2) +
         "\" font-size=\"10\">" + HtmlEscape(l.name) + "</text>";
    lx += 90;
  }
  return s + "</svg>";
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

std::string HtmlEscape(const std::string& text) {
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

std::vector<double> JointAngleCurve(const Take& take, std::size_t first, std::size_t last,
                                    Segment segment, const Pose& reference) {
  std::vector<double> out;
  for (std::size_t i = first; i <= last && i < take.frames.size(); ++i) {
    out.push_back(GeodesicAngleDeg(reference[Index(segment)], take.frames[i].pose[Index(segment)]));
  }
  return out;
}

const std::string& ReportCss() {
  static const std::string css =
      "body{font-family:sans-serif;margin:24px auto;max-width:900px;color:#222}"
      "h1{font-size:22px}h2{font-size:17px;margin-top:28px;border-bottom:1px solid #ddd}"
      "table{border-collapse:collapse;font-size:13px}td,th{padding:3px 8px;border-bottom:1px solid "
      "#eee;"
      "text-align:right}td:first-child,th:first-child,td.l{text-align:left}"
      ".score{font-size:40px;font-weight:bold}.cards{display:flex;gap:24px}.card{padding:8px 16px;"
      "background:#f5f7fa;border-radius:8px}.curves{display:flex;flex-wrap:wrap;gap:12px}"
      "svg.chart{width:100%;height:auto}.curves "
      "svg.chart{width:420px}.skipped{color:#9a4f00;font-weight:bold}"
      ".widened{color:#595959}.fine{color:#595959;font-size:11px}";
  return css;
}

std::string ProgressChart(const std::string& id, const std::vector<ProgressEntry>& progress) {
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

std::string RenderReportHtml(const ReportInput& in) {
  const std::string routine_title = in.routine ? in.routine->title : in.expert.info.routine;
  std::string h;
  h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">";
  h += "<title>E-Motion report: " + HtmlEscape(in.patient) + "</title>";
  h += "<style>" + ReportCss() + "</style></head><body>\n";
  h += "<h1>E-Motion report</h1>\n<p><b>Patient:</b> " + HtmlEscape(in.patient) +
       " &nbsp; <b>Routine:</b> " + HtmlEscape(routine_title) + " &nbsp; <b>Date:</b> " +
       HtmlEscape(in.date) +
       (in.session.empty() ? "" : " &nbsp; <b>Take:</b> " + HtmlEscape(in.session)) + "</p>\n";
  h += RenderReportBody(in);
  h += "<p class=\"fine\">Written by emotionctl. Scores are 0 to 100; see docs/coach.md for how "
       "they "
       "are computed.</p>\n</body></html>\n";
  return h;
}

std::string RenderReportBody(const ReportInput& in) {
  const Feedback& fb = in.feedback;
  std::string h;
  h += "<h2>Overall</h2><div class=\"cards\" id=\"overall\">";
  const std::pair<const char*, double> cards[] = {{"Score", fb.overall.score},
                                                  {"Pose", fb.overall.pose_score},
                                                  {"Timing", fb.overall.timing_score},
                                                  {"Smoothness", fb.overall.smoothness_score}};
  for (const auto& [name, v] : cards) {
    h += std::string("<div class=\"card\"><div>") + name + "</div><div class=\"score\">" +
         Num(v, 0) + "</div></div>";
  }
  h += "</div>\n";
  if (fb.worst_segment > 0) {
    h += "<p>The weakest part was <b>" + HtmlEscape(MilestoneName(in, fb.worst_segment)) +
         "</b>.</p>\n";
  }

  std::vector<std::string> labels;
  std::vector<double> pose, timing, smooth, combined, sparc_p, sparc_e;
  for (const SegmentFeedback& s : fb.segments) {
    const std::string name = MilestoneName(in, s.index);
    labels.push_back(std::to_string(s.index) + " " + name.substr(0, name.find(" (")));
    pose.push_back(s.pose.score);
    timing.push_back(s.timing.score);
    smooth.push_back(s.smoothness.score);
    combined.push_back(s.score);
    sparc_p.push_back(-s.smoothness.player_sparc);
    sparc_e.push_back(-s.smoothness.expert_sparc);
  }
  h += "<h2>Scores per milestone</h2>\n";
  h += BarChart(
      "scores-chart", "Pose, timing, smoothness and combined score of each milestone, 0 to 100",
      labels, {{"pose", pose}, {"timing", timing}, {"smoothness", smooth}, {"combined", combined}},
      0, 100, "");
  h += "\n<table id=\"scores-table\"><tr><th>Milestone</th><th>Score</th><th>Pose</th><th>Off "
       "by</th>"
       "<th>Timing</th><th>Tempo</th><th>Waited</th><th>Smoothness</th><th>Weakest joints</th>"
       "<th>What was off</th></tr>\n";
  for (const SegmentFeedback& s : fb.segments) {
    std::string worst;
    for (Segment b : s.worst_bones) {
      const double off = s.bones[Index(b)].geodesic_deg;
      if (!(off >= kNamedOffDeg)) continue;
      worst += (worst.empty() ? "" : ", ") + std::string(SegmentSpokenName(b)) + " " + Num(off, 0) +
               "&deg;";
    }
    if (worst.empty()) worst = "none";
    h += "<tr><td class=\"l\">" + SegmentNameCell(in, s) + "</td><td>" + Num(s.score, 0) +
         "</td><td>" + Num(s.pose.score, 0) + "</td><td>" + Num(s.pose.geodesic_deg) +
         "&deg;</td><td>" + Num(s.timing.score, 0) + "</td><td>" + Num(s.timing.tempo_ratio, 2) +
         "&times;</td><td>" + Num(s.timing.wait_s) + " s</td><td>" + Num(s.smoothness.score, 0) +
         "</td><td class=\"l\">" + worst + "</td><td class=\"l\">" + DeviationWords(s) +
         "</td></tr>\n";
  }
  h += "</table>\n";
  if (std::any_of(fb.segments.begin(), fb.segments.end(),
                  [](const SegmentFeedback& s) { return s.skipped; })) {
    h += "<p><span class=\"skipped\">skipped</span>: the patient did not hold the pose, and the "
         "coach "
         "went on after they had tried for a while.</p>\n";
  }

  // Joint angle curves for the three weakest segments, each for its worst body segment.
  std::vector<const SegmentFeedback*> weakest;
  for (const SegmentFeedback& s : fb.segments) weakest.push_back(&s);
  std::sort(weakest.begin(), weakest.end(),
            [](const SegmentFeedback* a, const SegmentFeedback* b) { return a->score < b->score; });
  if (weakest.size() > 3) weakest.resize(3);
  h += "<h2>Joint angles in the weakest parts</h2>\n<p>Each curve is the body segment's angle away "
       "from the standing start pose, in degrees, from the start of the part; the expert in blue, "
       "the player in red.</p><div class=\"curves\" id=\"curves\">\n";
  const Pose reference =
      in.routine ? in.routine->start_pose
                 : (in.expert.frames.empty() ? IdentityPose() : in.expert.frames[0].pose);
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
    h += "<div><b>" + std::to_string(s->index) + ". " + HtmlEscape(MilestoneName(in, s->index)) +
         "</b>: " + std::string(SegmentSpokenName(bone)) + "<br>";
    h += LineChart("curve-" + std::to_string(s->index),
                   std::string(SegmentSpokenName(bone)) +
                       " angle in degrees over the part, expert and player",
                   {expert, player}, " s", "&deg;") +
         "</div>\n";
  }
  h += "</div>\n";

  h += "<h2>Smoothness per milestone</h2>\n<p>Spectral arc length (SPARC) of the angular speed, "
       "shown "
       "as &minus;SPARC: lower is smoother.</p>\n";
  double sparc_top = 4.0;
  for (double v : sparc_p) {
    if (std::isfinite(v)) sparc_top = std::max(sparc_top, std::ceil(v));
  }
  h += BarChart("smoothness-chart",
                "Minus SPARC of each milestone, player and expert: lower is smoother", labels,
                {{"player", sparc_p}, {"expert", sparc_e}}, 0, sparc_top, "");

  h += "\n<h2>Progress</h2>\n";
  if (in.progress.size() < 2) {
    h += "<p id=\"progress\">This is the first session";
    h += in.progress.empty() ? "." : " on record.";
    h += "</p>\n";
  } else {
    h += "<div id=\"progress\">" + ProgressChart("progress-chart", in.progress) +
         "<p>Sessions 1 to " + std::to_string(in.progress.size()) + ", from " +
         HtmlEscape(in.progress.front().date) + " to " + HtmlEscape(in.progress.back().date) +
         ".</p></div>\n";
  }
  return h;
}

}  // namespace emotion::client
