// The therapist's report: the overall scores, a table and charts per milestone, the joint angles
// of the weakest parts and the progress, with inline SVG charts. The markup is templates in
// client/lib/templates/ (templates.h); this lays out the charts and hands the figures to them.
// emotionctl writes it as one self-contained page (no external assets); the web portal shows the
// same body as its session page. Pure: it formats what it is given. FetchReport (report_source.h)
// gathers it from a server.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "emotion/feedback.h"
#include "emotion/routine.h"

namespace emotion::client {

struct ProgressEntry {
  std::string date;  // "2026-12-13"
  double score = 0, pose = 0, timing = 0, smoothness = 0;
};

struct ReportInput {
  std::string patient;
  std::string session;             // "session 12" or a file name
  std::string date;                // when the take was recorded
  std::optional<Routine> routine;  // milestone titles; may be missing
  Feedback feedback;
  Take expert;
  Take player;
  std::vector<ProgressEntry> progress;  // oldest first; may be empty
};

// The whole page, its style sheet inline (report_page.html).
std::string RenderReportHtml(const ReportInput& in);
// The sections alone (from the first <h2> on), for a page of the caller's: no inline style or
// script, so a strict Content-Security-Policy holds; ReportCss() styles it (report.css).
std::string RenderReportBody(const ReportInput& in);
const std::string& ReportCss();

// The four scores (0..100) of each session, oldest first, as lines over the session number.
std::string ProgressChart(const std::string& id, const std::vector<ProgressEntry>& progress);

// The body segment whose joint angle curve is drawn for routine segment k: its worst one.
// Angle curves show each body segment's angle away from its start-pose orientation (degrees,
// relative orientation), player against expert, each on its own clock from the segment's start.
std::vector<double> JointAngleCurve(const Take& take, std::size_t first, std::size_t last,
                                    Segment segment, const Pose& reference);

// What is wrong with the report's templates (TemplateSet::CheckAll), or empty.
std::string CheckReportTemplates();

}  // namespace emotion::client
