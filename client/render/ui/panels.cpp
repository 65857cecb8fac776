#include "ui/panels.h"

#include <imgui.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <ctime>

#include "emotion/correction.h"
#include "ui/charts.h"
#include "ui/imgui_layer.h"
#include "ui/today_panel.h"

namespace emotion::render {
namespace {

constexpr ImU32 kScoreColour = IM_COL32(70, 110, 200, 255);
constexpr ImU32 kPoseColour = IM_COL32(77, 190, 115, 255);
constexpr ImU32 kTimingColour = IM_COL32(245, 178, 51, 255);
constexpr ImU32 kSmoothColour = IM_COL32(160, 110, 210, 255);
constexpr ImU32 kPlayerCurve = IM_COL32(220, 120, 60, 255);
constexpr ImU32 kExpertCurve = IM_COL32(70, 110, 200, 255);
const ImVec4 kOffText = ImVec4(0.80f, 0.16f, 0.12f, 1.0f);
// A link losing this share of its pings is shown in the warning colour: its samples come late or
// not at all.
constexpr float kPoorLinkLoss = 0.1f;
const ImVec4 kCalmText = ImVec4(0.20f, 0.55f, 0.32f, 1.0f);
const ImVec4 kHintText = ImVec4(0.10f, 0.35f, 0.75f, 1.0f);
const ImVec4 kSkippedText = ImVec4(0.55f, 0.35f, 0.05f, 1.0f);

constexpr ImGuiWindowFlags kFixed = ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize |
                                    ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_NoSavedSettings;

// Returns the bar's bottom edge, where the other panels start.
float TopBar(const ViewState& view, UiState& ui, UiActions& actions, float width) {
  ImGui::SetNextWindowPos(ImVec2(10, 10));
  ImGui::SetNextWindowSize(ImVec2(width - 20, 0));
  ImGui::Begin("##top", nullptr,
               kFixed | ImGuiWindowFlags_NoTitleBar | ImGuiWindowFlags_AlwaysAutoResize);
  ImGui::Text("E-Motion  |  %s", view.title.c_str());
  ImGui::SameLine();
  ImGui::TextDisabled("%s", view.source.c_str());
  for (Mode m : kAllModes) {
    const bool current = m == ui.mode;
    if (current)
      ImGui::PushStyleColor(ImGuiCol_Button, ImGui::GetStyleColorVec4(ImGuiCol_ButtonActive));
    if (ImGui::Button(std::string(ModeTitle(m)).c_str())) actions.mode = m;
    if (current) ImGui::PopStyleColor();
    ImGui::SameLine();
  }
  ImGui::NewLine();
  ImGui::TextUnformatted("camera");
  ImGui::SameLine();
  for (CameraPreset p : {CameraPreset::kFront, CameraPreset::kSide, CameraPreset::kThreeQuarter}) {
    if (ImGui::SmallButton(std::string(CameraPresetName(p)).c_str())) actions.camera = p;
    ImGui::SameLine();
  }
  ImGui::TextDisabled("|");
  ImGui::SameLine();
  int guide = static_cast<int>(ui.guide);
  ImGui::TextUnformatted("guide");
  ImGui::SameLine();
  ImGui::RadioButton("beside", &guide, static_cast<int>(GuideLayout::kBeside));
  ImGui::SameLine();
  ImGui::RadioButton("overlay", &guide, static_cast<int>(GuideLayout::kOverlay));
  ImGui::SameLine();
  ImGui::RadioButton("off", &guide, static_cast<int>(GuideLayout::kOff));
  ui.guide = static_cast<GuideLayout>(guide);
  ImGui::SameLine();
  ImGui::Checkbox("mute", &ui.mute);
  if (!view.status.empty())
    ImGui::TextColored(ImVec4(0.55f, 0.35f, 0.05f, 1.0f), "%s", view.status.c_str());
  const float bottom = ImGui::GetWindowPos().y + ImGui::GetWindowSize().y;
  ImGui::End();
  return bottom + 10.0f;
}

void Timeline(const ViewState& view, UiState& ui, UiActions& actions, float width, float height) {
  if (view.duration_s <= 0) return;
  ImGui::SetNextWindowPos(ImVec2(10, height - 62));
  ImGui::SetNextWindowSize(ImVec2(width - 20, 52));
  ImGui::Begin("##timeline", nullptr, kFixed | ImGuiWindowFlags_NoTitleBar);
  if (ImGui::Button(ui.playing ? "Pause" : "Play", ImVec2(64, 0))) ui.playing = !ui.playing;
  ImGui::SameLine();
  float t = static_cast<float>(view.time_s);
  char label[64];
  std::snprintf(label, sizeof label, "%.1f / %.1f s", view.time_s, view.duration_s);
  ImGui::SetNextItemWidth(-1);
  if (ImGui::SliderFloat("##t", &t, 0.0f, static_cast<float>(view.duration_s), label)) {
    actions.seek_s = static_cast<double>(t);
  }
  ImGui::End();
}

// The milestone the expert just went on from without the player holding it, or 0.
std::uint32_t JustSkipped(const ViewState& view) {
  if (view.waiting || view.finished || view.skipped.empty()) return 0;
  return view.skipped.back() == view.completed ? view.completed : 0;
}

// The coach's banner: the milestone's name in large friendly type and its instruction; in live
// mode what to change once the player has tried a while, and the tolerance when it was widened.
void MilestoneBanner(const ViewState& view, float width, float top) {
  if (view.milestone == 0 || view.milestone_title.empty()) return;
  // On the left, clear of the avatars in the middle.
  const float w = std::min(380.0f, width * 0.3f);
  ImGui::SetNextWindowPos(ImVec2(10, top));
  ImGui::SetNextWindowSize(ImVec2(w, 0));
  ImGui::Begin("##milestone", nullptr,
               kFixed | ImGuiWindowFlags_NoTitleBar | ImGuiWindowFlags_AlwaysAutoResize);
  ImGui::TextDisabled("Milestone %u of %u", view.milestone, view.milestone_count);
  ImGui::PushTextWrapPos(0.0f);
  PushTextSize(TextSize::kTitle);
  ImGui::TextUnformatted(view.milestone_title.c_str());
  PopTextSize();
  ImGui::TextUnformatted(view.instruction.c_str());
  if (view.mode == Mode::kLive && view.waiting && !view.hint.empty()) {
    ImGui::Spacing();
    // Sentence case: the hint is a clause ("raise your left arm ...").
    std::string hint = view.hint;
    hint[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(hint[0])));
    PushTextSize(TextSize::kScore);
    ImGui::TextColored(kHintText, "%s", hint.c_str());
    PopTextSize();
  }
  if (view.mode == Mode::kLive && view.waiting &&
      view.tolerance_deg > view.milestone_tolerance_deg + 1e-6) {
    ImGui::TextDisabled("Tolerance widened to %.0f degrees (from %.0f)", view.tolerance_deg,
                        view.milestone_tolerance_deg);
  }
  if (view.mode == Mode::kLive) {
    if (const std::uint32_t k = JustSkipped(view))
      ImGui::TextDisabled("Pose %u skipped. Let's go on.", k);
  }
  ImGui::PopTextWrapPos();
  ImGui::End();
}

void LiveCues(const ViewState& view, float width, float top) {
  const float w = std::min(330.0f, width * 0.28f);
  ImGui::SetNextWindowPos(ImVec2(width - w - 10, top));
  ImGui::SetNextWindowSize(ImVec2(w, 0));
  ImGui::Begin("Coach", nullptr, kFixed | ImGuiWindowFlags_AlwaysAutoResize);
  const float routine = view.milestone_count ? static_cast<float>(view.completed) /
                                                   static_cast<float>(view.milestone_count)
                                             : 0.0f;
  char text[96];
  if (view.skipped.empty()) {
    std::snprintf(text, sizeof text, "%u of %u poses done", view.completed, view.milestone_count);
  } else {
    std::snprintf(text, sizeof text, "%u of %u poses done (%zu skipped)", view.completed,
                  view.milestone_count, view.skipped.size());
  }
  ImGui::TextUnformatted("Routine");
  ImGui::ProgressBar(routine, ImVec2(-1, 0), text);
  if (view.finished) {
    ImGui::TextColored(kCalmText, "Routine complete. Well done!");
  } else if (view.waiting) {
    ImGui::PushStyleColor(ImGuiCol_Text, kCalmText);
    ImGui::TextWrapped("The guide waits for you: hold the pose");
    ImGui::PopStyleColor();
    std::snprintf(text, sizeof text, "hold %.1f / %.1f s", view.held_s, view.hold_s);
    ImGui::ProgressBar(static_cast<float>(view.hold_progress), ImVec2(-1, 0), text);
  } else if (JustSkipped(view) != 0) {
    ImGui::TextColored(kCalmText, "Skipped that one. Follow the guide");
  } else {
    ImGui::TextDisabled("Follow the guide");
  }
  if (view.worst.empty() && view.errors) {
    ImGui::TextColored(kCalmText, "Every segment within %.0f degrees", view.tolerance_deg);
  }
  for (const std::string& w : view.worst) ImGui::TextColored(kOffText, "%s", w.c_str());
  ImGui::End();
}

void Calibration(const ViewState& view, UiState& ui, UiActions& actions, double now_s, float width,
                 float top) {
  const float w = std::min(420.0f, width * 0.36f);
  ImGui::SetNextWindowPos(ImVec2(width - w - 10, top));
  ImGui::SetNextWindowSize(ImVec2(w, 0));
  ImGui::Begin("Calibration", nullptr, kFixed | ImGuiWindowFlags_AlwaysAutoResize);
  const bool counting = now_s < ui.countdown_ends_at;
  ImGui::BeginDisabled(!ui.can_calibrate || counting);
  if (ImGui::Button("Full reset", ImVec2(120, 0))) actions.reset = ResetKind::kFull;
  ImGui::SameLine();
  if (ImGui::Button("Heading reset", ImVec2(120, 0))) actions.reset = ResetKind::kHeading;
  ImGui::EndDisabled();
  ImGui::SetNextItemWidth(140);
  ImGui::SliderFloat("countdown", &ui.countdown_s, 0.0f, 10.0f, "%.0f s");
  if (counting) {
    PushTextSize(TextSize::kCountdown);
    ImGui::Text("%s in %.0f",
                ui.countdown_kind == ResetKind::kFull ? "Stand tall, arms out" : "Face ahead",
                std::ceil(ui.countdown_ends_at - now_s));
    PopTextSize();
  }
  ImGui::TextWrapped(
      "Full reset: stand upright, legs straight, arms out level, look ahead. "
      "Heading reset: any posture, face where forward should be.");
  if (!ui.calibration_result.empty()) ImGui::TextDisabled("%s", ui.calibration_result.c_str());
  if (ui.can_record) {
    ImGui::Separator();
    if (ui.recording || ui.record_counting) {
      if (ImGui::Button(ui.recording ? "Stop recording" : "Cancel", ImVec2(160, 0)))
        actions.record = false;
    } else if (ImGui::Button("Record expert", ImVec2(160, 0))) {
      actions.record = true;
    }
    if (ui.record_counting) {
      PushTextSize(TextSize::kCountdown);
      ImGui::Text("Recording in %.0f", std::ceil(ui.record_starts_at - now_s));
      PopTextSize();
    } else if (ui.recording) {
      ImGui::TextColored(kOffText, "Recording: perform the routine, then Stop");
    }
    if (!ui.record_result.empty()) ImGui::TextWrapped("%s", ui.record_result.c_str());
  }
  ImGui::Separator();
  ImGui::TextUnformatted("Sensors");
  if (view.sensors.empty()) {
    ImGui::TextDisabled("no sensor report yet");
  } else if (ImGui::BeginTable("sensors", 6,
                               ImGuiTableFlags_RowBg | ImGuiTableFlags_SizingStretchProp)) {
    for (const char* h : {"segment", "rate", "battery", "signal", "link", "dropped"})
      ImGui::TableSetupColumn(h);
    ImGui::TableHeadersRow();
    for (const SensorRow& s : view.sensors) {
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      if (s.silent) {
        ImGui::TextColored(kOffText, "%s (silent)", s.segment.c_str());
      } else {
        ImGui::TextUnformatted(s.segment.c_str());
      }
      ImGui::TableNextColumn();
      ImGui::Text("%.0f Hz", static_cast<double>(s.rate_hz));
      ImGui::TableNextColumn();
      if (s.battery < 0)
        ImGui::TextDisabled("?");
      else
        ImGui::Text("%.0f%%", static_cast<double>(s.battery) * 100.0);
      ImGui::TableNextColumn();
      if (s.signal_dbm == 0)
        ImGui::TextDisabled("?");
      else
        ImGui::Text("%d dBm", s.signal_dbm);
      ImGui::TableNextColumn();
      // The agent's pings (SlimeVR): round trip and the share lost; "?" for a sensor not pinged.
      if (s.packet_loss < 0) {
        ImGui::TextDisabled("?");
      } else if (s.latency_ms <= 0) {
        ImGui::TextColored(kOffText, "%.0f%% lost", static_cast<double>(s.packet_loss) * 100.0);
      } else {
        const bool poor = s.packet_loss >= kPoorLinkLoss;
        char link[48];
        std::snprintf(link, sizeof link, s.latency_ms < 10 ? "%.1f ms %.0f%%" : "%.0f ms %.0f%%",
                      static_cast<double>(s.latency_ms),
                      static_cast<double>(s.packet_loss) * 100.0);
        if (poor)
          ImGui::TextColored(kOffText, "%s", link);
        else
          ImGui::TextUnformatted(link);
      }
      ImGui::TableNextColumn();
      ImGui::Text("%llu", static_cast<unsigned long long>(s.dropped));
    }
    ImGui::EndTable();
  }
  ImGui::End();
}

// The history list: the player's sessions, newest first, one of them shown.
void SessionList(const ResultsView& r, UiActions& actions) {
  ImGui::TextUnformatted("Your sessions");
  if (!ImGui::BeginTable(
          "sessions", 4,
          ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY | ImGuiTableFlags_SizingStretchProp,
          ImVec2(0, 110))) {
    return;
  }
  for (const char* h : {"session", "started (UTC)", "state", "score"}) ImGui::TableSetupColumn(h);
  ImGui::TableHeadersRow();
  for (auto it = r.sessions.rbegin(); it != r.sessions.rend(); ++it) {
    ImGui::TableNextRow();
    ImGui::TableNextColumn();
    const std::string label = std::to_string(it->id) + " " + it->routine;
    if (ImGui::Selectable(label.c_str(), it->id == r.shown_session,
                          ImGuiSelectableFlags_SpanAllColumns) &&
        it->id != r.shown_session) {
      actions.open_session = it->id;
    }
    ImGui::TableNextColumn();
    const std::time_t t = static_cast<std::time_t>(it->started_unix);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char when[32];
    std::strftime(when, sizeof when, "%Y-%m-%d %H:%M", &tm);
    ImGui::TextUnformatted(when);
    ImGui::TableNextColumn();
    ImGui::TextUnformatted(it->state.c_str());
    ImGui::TableNextColumn();
    ImGui::Text("%.0f", it->score);
  }
  ImGui::EndTable();
}

void Results(const ViewState& view, UiState& ui, UiActions& actions, float width, float height,
             float top) {
  const ResultsView& r = view.results;
  ImGui::SetNextWindowPos(ImVec2(10, top));
  ImGui::SetNextWindowSize(ImVec2(width - 20, height - top - 10));
  ImGui::Begin("Results", nullptr, kFixed);
  if (!r.feedback) {
    ImGui::TextColored(kOffText, "No feedback: %s", r.feedback_error.c_str());
  } else {
    const Feedback& f = *r.feedback;
    const float col = (ImGui::GetContentRegionAvail().x - 16) * 0.5f;
    ImGui::BeginGroup();
    PushTextSize(TextSize::kScore);
    ImGui::Text("Overall %.0f", f.overall.score);
    PopTextSize();
    GroupedBarChart(
        "overall", {"overall", "pose", "timing", "smoothness"},
        {{"score",
          {static_cast<float>(f.overall.score), static_cast<float>(f.overall.pose_score),
           static_cast<float>(f.overall.timing_score),
           static_cast<float>(f.overall.smoothness_score)},
          kScoreColour}},
        100.0f, col * 0.55f, 150);
    ImGui::TextUnformatted("Per milestone: pose, timing, smoothness");
    std::vector<std::string> labels;
    ChartSeries pose{"pose", {}, kPoseColour}, timing{"timing", {}, kTimingColour},
        smooth{"smoothness", {}, kSmoothColour};
    for (const SegmentFeedback& s : f.segments) {
      labels.push_back(std::to_string(s.index));
      pose.values.push_back(static_cast<float>(s.pose.score));
      timing.values.push_back(static_cast<float>(s.timing.score));
      smooth.values.push_back(static_cast<float>(s.smoothness.score));
    }
    GroupedBarChart("segments", labels, {pose, timing, smooth}, 100.0f, col, 170);
    ImGui::TextColored(ImGui::ColorConvertU32ToFloat4(kPoseColour), "pose");
    ImGui::SameLine();
    ImGui::TextColored(ImGui::ColorConvertU32ToFloat4(kTimingColour), "timing");
    ImGui::SameLine();
    ImGui::TextColored(ImGui::ColorConvertU32ToFloat4(kSmoothColour), "smoothness");
    ImGui::EndGroup();
    ImGui::SameLine(0, 16);
    ImGui::BeginGroup();
    ImGui::TextUnformatted("Worst joints per milestone");
    if (ImGui::BeginTable(
            "worst", 4,
            ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY | ImGuiTableFlags_SizingStretchProp,
            ImVec2(col, 190))) {
      ImGui::TableSetupColumn("milestone", ImGuiTableColumnFlags_WidthStretch, 1.0f);
      ImGui::TableSetupColumn("score", ImGuiTableColumnFlags_WidthFixed, 44.0f);
      ImGui::TableSetupColumn("worst joints", ImGuiTableColumnFlags_WidthStretch, 1.4f);
      ImGui::TableSetupColumn("what was off", ImGuiTableColumnFlags_WidthStretch, 1.4f);
      ImGui::TableHeadersRow();
      for (const SegmentFeedback& s : f.segments) {
        ImGui::TableNextRow();
        ImGui::TableNextColumn();
        std::string title = s.index >= 1 && s.index <= r.milestone_titles.size()
                                ? r.milestone_titles[s.index - 1]
                                : "";
        title = std::to_string(s.index) + " " +
                title.substr(0, title.find(" ("));  // without the Sanskrit
        ImGui::TextWrapped("%s", title.c_str());
        if (s.skipped) ImGui::TextColored(kSkippedText, "skipped");
        ImGui::TableNextColumn();
        ImGui::Text("%.0f", s.score);
        ImGui::TableNextColumn();
        std::string worst;
        for (Segment b : s.worst_bones) {
          if (!worst.empty()) worst += ", ";
          char deg[32];
          std::snprintf(deg, sizeof deg, " %.0f deg", s.bones[Index(b)].geodesic_deg);
          worst += std::string(SegmentSpokenName(b)) + deg;
        }
        ImGui::TextWrapped("%s", worst.c_str());
        ImGui::TableNextColumn();
        if (s.deviations.empty()) ImGui::TextDisabled("-");
        for (const JointDeviation& d : s.deviations)
          ImGui::TextWrapped("%s", DeviationText(d).c_str());
      }
      ImGui::EndTable();
    }
    ImGui::TextUnformatted("Joint angle, player vs expert:");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(160);
    if (ImGui::BeginCombo("##segment", std::string(SegmentSpokenName(ui.curve_segment)).c_str())) {
      for (Segment s : kAllSegments) {
        if (ImGui::Selectable(std::string(SegmentSpokenName(s)).c_str(), s == ui.curve_segment))
          ui.curve_segment = s;
      }
      ImGui::EndCombo();
    }
    const std::size_t i = Index(ui.curve_segment);
    float y_max = 30.0f;
    for (float v : r.player_curves[i]) y_max = std::max(y_max, v);
    for (float v : r.expert_curves[i]) y_max = std::max(y_max, v);
    std::vector<std::string> ticks;
    for (std::size_t k = 1; k <= r.milestone_titles.size(); ++k) ticks.push_back(std::to_string(k));
    LineChart("curves",
              {{"player", r.player_curves[i], kPlayerCurve},
               {"expert", r.expert_curves[i], kExpertCurve}},
              0.0f, std::ceil(y_max / 30.0f) * 30.0f, ticks, col, 150);
    ImGui::TextColored(ImGui::ColorConvertU32ToFloat4(kPlayerCurve), "player");
    ImGui::SameLine();
    ImGui::TextColored(ImGui::ColorConvertU32ToFloat4(kExpertCurve), "expert");
    ImGui::SameLine();
    ImGui::TextDisabled("(degrees from the parent, by milestone)");
    ImGui::EndGroup();
  }
  ImGui::Separator();
  if (!r.sessions.empty()) SessionList(r, actions);
  ImGui::TextUnformatted("Progress over earlier sessions");
  if (r.progress.empty()) {
    ImGui::TextDisabled("no earlier sessions (the history needs --server or --history)");
  } else {
    ChartSeries overall{"score", {}, kScoreColour}, pose{"pose", {}, kPoseColour};
    for (const ProgressPoint& p : r.progress) {
      overall.values.push_back(static_cast<float>(p.score));
      pose.values.push_back(static_cast<float>(p.pose_score));
    }
    LineChart("progress", {overall, pose}, 0.0f, 100.0f, {}, ImGui::GetContentRegionAvail().x, 110);
    ImGui::TextDisabled("%zu sessions, oldest left; blue: overall, green: pose", r.progress.size());
  }
  ImGui::End();
}

}  // namespace

void DrawPanels(const ViewState& view, UiState& ui, UiActions& actions, double now_s, int width,
                int height) {
  const auto w = static_cast<float>(width);
  const auto h = static_cast<float>(height);
  if (ui.today && ui.today->phase == TodayPhase::kToday) {
    TodayPanel(*ui.today, actions.today, w, h);
    return;
  }
  const float top = TopBar(view, ui, actions, w);
  switch (view.mode) {
    case Mode::kCalibrate:
      Calibration(view, ui, actions, now_s, w, top);
      break;
    case Mode::kExpert:
      MilestoneBanner(view, w, top);
      Timeline(view, ui, actions, w, h);
      break;
    case Mode::kLive:
      MilestoneBanner(view, w, top);
      LiveCues(view, w, top);
      Timeline(view, ui, actions, w, h);
      break;
    case Mode::kPlayback:
      MilestoneBanner(view, w, top);
      Timeline(view, ui, actions, w, h);
      break;
    case Mode::kResults:
      Results(view, ui, actions, w, h, top);
      break;
  }
  // Over the mode's panels.
  if (ui.today && ui.today->phase == TodayPhase::kSession)
    EndSessionButton(*ui.today, actions.today, w, h);
  if (ui.today && ui.today->phase == TodayPhase::kRating)
    RatingDialog(*ui.today, actions.today, w, h);
}

}  // namespace emotion::render
