// The therapist's report: one self-contained HTML page (no external assets) with inline SVG
// charts drawn here. Pure: it formats what it is given.
#pragma once

#include <string>
#include <vector>

#include "emotion/feedback.h"
#include "emotion/routine.h"

namespace emotion::ctl {

struct ProgressEntry {
  std::string date;  // "2026-12-13"
  double score = 0, pose = 0, timing = 0, smoothness = 0;
};

struct ReportInput {
  std::string patient;
  std::string session;  // "session 12" or a file name
  std::string date;     // when the take was recorded
  const Routine* routine = nullptr;  // milestone titles; may be null
  Feedback feedback;
  Take expert;
  Take player;
  std::vector<ProgressEntry> progress;  // oldest first; may be empty
};

std::string RenderReportHtml(const ReportInput& in);

// The body segment whose joint angle curve is drawn for routine segment k: its worst one.
// Angle curves show each body segment's angle away from its start-pose orientation (degrees,
// relative orientation), player against expert, each on its own clock from the segment's start.
std::vector<double> JointAngleCurve(const Take& take, std::size_t first, std::size_t last,
                                    Segment segment, const Pose& reference);

// Escapes &, <, >, " and ' for HTML text and attributes.
std::string HtmlEscape(const std::string& text);

}  // namespace emotion::ctl
