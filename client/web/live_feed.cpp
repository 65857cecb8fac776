#include "live_feed.h"

#include <cmath>
#include <cstdio>

#include "emotion/feedback.h"
#include "emotion/feedback_json.h"
#include "emotion/v1/codec.h"
#include "emotion/v1/names.h"

namespace emotion::web {
namespace {

void AppendNumber(std::string& out, double v, int decimals) {
  if (!std::isfinite(v)) v = 0;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  out += buf;
}

// The proximal and distal point of each segment, canonical order: [[x,y,z], ...] (20 points), in
// metres, for a body standing on the floor.
bool AppendPoints(std::string& out, const v1::PoseFrame& frame, const BodyDimensions& body) {
  Result<Frame> relative = v1::FrameFromProto(frame);
  if (!relative.ok()) return false;
  const Pose global = ToGlobal(relative->pose);
  const BodyPoints points = ForwardKinematics(global, body, GroundedRoot(global, body));
  out += '[';
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    for (const Vec3* p : {&points.proximal[s], &points.distal[s]}) {
      if (out.back() != '[') out += ',';
      out += '[';
      AppendNumber(out, p->x, 3);
      out += ',';
      AppendNumber(out, p->y, 3);
      out += ',';
      AppendNumber(out, p->z, 3);
      out += ']';
    }
  }
  out += ']';
  return true;
}

std::string Event(const char* name, const std::string& data) {
  return std::string("event: ") + name + "\ndata: " + data + "\n\n";
}

// The words of the live view's script (static/live.js) for the coach's events.
const char* KindName(CoachEvent::Kind kind) {
  switch (kind) {
    case CoachEvent::Kind::kMilestoneReached:
      return "reached";
    case CoachEvent::Kind::kMilestoneCompleted:
      return "completed";
    case CoachEvent::Kind::kFinished:
      return "finished";
    case CoachEvent::Kind::kAssist:
      return "assist";
  }
  return "unknown";
}

}  // namespace

std::string JsonString(const std::string& text) {
  // The coach's JSON quoting (feedback.h), and never a raw '<': the text may end up in a page.
  const std::string quoted = emotion::JsonString(text);
  std::string out;
  out.reserve(quoted.size());
  for (char c : quoted) {
    if (c == '<') {
      out += "\\u003c";
    } else {
      out += c;
    }
  }
  return out;
}

std::string EncodeLiveEvent(const v1::WatchEvent& event, const BodyDimensions& body) {
  switch (event.body_case()) {
    case v1::WatchEvent::kSession: {
      const v1::Session& s = event.session();
      std::string d = "{\"state\":" + JsonString(v1::SessionStateName(s.state())) +
                      ",\"mode\":" + JsonString(v1::SessionModeName(s.mode())) +
                      ",\"milestones_completed\":" + std::to_string(s.milestones_completed()) + "}";
      return Event("session", d);
    }
    case v1::WatchEvent::kMilestone: {
      // A kind this portal does not know (a newer server's) is not shown.
      const std::optional<CoachEvent> m = v1::CoachEventFromProto(event.milestone());
      if (!m) return {};
      std::string d = "{\"kind\":" + JsonString(KindName(m->kind)) +
                      ",\"number\":" + std::to_string(m->milestone) +
                      ",\"skipped\":" + (m->skipped ? "true" : "false") +
                      ",\"hint\":" + JsonString(m->hint) + "}";
      return Event("milestone", d);
    }
    case v1::WatchEvent::kFeedbackJson: {
      Result<Feedback> fb = FeedbackFromJson(event.feedback_json());
      if (!fb.ok()) return {};
      std::string d = "{\"score\":";
      AppendNumber(d, fb->overall.score, 1);
      return Event("feedback", d + "}");
    }
    case v1::WatchEvent::kSensors:
      return {};
    case v1::WatchEvent::BODY_NOT_SET:
      break;
  }
  if (!event.has_player() && !event.has_expert() && !event.has_gate()) return {};
  std::string d = "{\"t\":";
  AppendNumber(d, event.session_time_s(), 2);
  if (event.has_player()) {
    // Every player frame since the last event, oldest first, each with its sensor time: the
    // browser plays them out at their own pace (a small buffer), so the avatar moves at the
    // agent's rate even when frames arrive in batches.
    d += ",\"players\":[";
    bool any = false;
    auto add = [&](const v1::PoseFrame& f) {
      std::string one = "{\"t\":";
      AppendNumber(one, f.sensor_time_s(), 3);
      one += ",\"p\":";
      if (!AppendPoints(one, f, body)) return;  // a frame that does not check out is not drawn
      d += (any ? "," : "") + one + "}";
      any = true;
    };
    for (const v1::PoseFrame& f : event.earlier_player()) add(f);
    add(event.player());
    if (!any) return {};
    d += "]";
  }
  if (event.has_expert()) {
    d += ",\"expert\":";
    if (!AppendPoints(d, event.expert(), body)) return {};
  }
  if (event.has_gate()) {
    const v1::GateState& g = event.gate();
    if (g.segments_size() != static_cast<int>(kSegmentCount)) return {};
    d +=
        ",\"gate\":{\"waiting\":true,\"milestone\":" + std::to_string(g.milestone()) + ",\"held\":";
    AppendNumber(d, g.held_s(), 2);
    d += ",\"progress\":";
    AppendNumber(d, g.hold_progress(), 3);
    d += ",\"tolerance\":";
    AppendNumber(d, g.tolerance_deg(), 1);
    d += ",\"hint\":" + JsonString(g.hint()) + ",\"error\":[";
    for (int i = 0; i < g.segments_size(); ++i) {
      if (i) d += ',';
      AppendNumber(d, g.segments(i).error_deg(), 1);
    }
    d += "],\"within\":[";
    for (int i = 0; i < g.segments_size(); ++i) {
      if (i) d += ',';
      // A segment the milestone does not weigh cannot be off.
      d += g.segments(i).within() || !g.segments(i).weighed() ? "true" : "false";
    }
    d += "]}";
  }
  return Event("frame", d + "}");
}

std::string EncodeLiveEnd(const std::string& message) {
  return Event("end", "{\"message\":" + JsonString(message) + "}");
}

}  // namespace emotion::web
