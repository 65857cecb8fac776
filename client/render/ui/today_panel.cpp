#include "ui/today_panel.h"

#include <imgui.h>

#include <algorithm>
#include <cstdio>

#include "ui/charts.h"
#include "ui/imgui_layer.h"

namespace emotion::render {
namespace {

constexpr ImU32 kScoreColour = IM_COL32(70, 110, 200, 255);
const ImVec4 kDueText = ImVec4(0.10f, 0.35f, 0.75f, 1.0f);
const ImVec4 kCalmText = ImVec4(0.20f, 0.55f, 0.32f, 1.0f);
constexpr ImGuiWindowFlags kFixed = ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize |
                                    ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_NoSavedSettings;

void Wrapped(const std::string& text) {
  if (!text.empty()) ImGui::TextWrapped("%s", text.c_str());
}

void Routines(const TodayView& v, TodayPress& press) {
  if (v.routines.empty()) {
    ImGui::TextDisabled("No routine to start: ask your therapist to assign one.");
    return;
  }
  if (!ImGui::BeginTable("routines", 3, ImGuiTableFlags_RowBg | ImGuiTableFlags_SizingStretchProp))
    return;
  ImGui::TableSetupColumn("routine", ImGuiTableColumnFlags_WidthStretch, 1.6f);
  ImGui::TableSetupColumn("gate", ImGuiTableColumnFlags_WidthStretch, 1.4f);
  ImGui::TableSetupColumn("", ImGuiTableColumnFlags_WidthFixed, 70.0f);
  for (const TodayRoutine& r : v.routines) {
    ImGui::PushID(r.routine_id.c_str());
    ImGui::TableNextRow();
    ImGui::TableNextColumn();
    ImGui::TextUnformatted(r.title.c_str());
    ImGui::TableNextColumn();
    if (r.tolerance_deg > 0) {
      ImGui::Text("within %.0f degrees, hold %.1f s; %u done", r.tolerance_deg, r.hold_s,
                  r.sessions);
    } else {
      ImGui::TextDisabled("the routine's own gate");
    }
    ImGui::TableNextColumn();
    if (ImGui::Button("Start")) press.start = r.routine_id;
    ImGui::PopID();
  }
  ImGui::EndTable();
}

}  // namespace

void TodayPanel(TodayState& today, TodayPress& press, float width, float height) {
  const TodayView& v = today.view;
  const float w = std::min(width - 40, 760.0f);
  ImGui::SetNextWindowPos(ImVec2((width - w) * 0.5f, 20));
  ImGui::SetNextWindowSize(ImVec2(w, height - 40));
  ImGui::Begin("Today", nullptr, kFixed | ImGuiWindowFlags_NoTitleBar);
  PushTextSize(TextSize::kTitle);
  ImGui::Text("Today%s%s", v.today.empty() ? "" : ", ", v.today.c_str());
  PopTextSize();
  ImGui::PushTextWrapPos(0);
  ImGui::TextColored(v.due_today ? kDueText : kCalmText, "%s", DueLine(v).c_str());
  Wrapped(WeekLine(v));
  if (const std::string streak = StreakLine(v); !streak.empty())
    ImGui::TextColored(kCalmText, "%s", streak.c_str());
  if (!v.note.empty()) ImGui::TextWrapped("From your therapist: %s", v.note.c_str());
  ImGui::PopTextWrapPos();
  ImGui::Separator();
  ImGui::TextUnformatted("Your last sessions");
  const std::vector<float> line = ProgressLine(v);
  if (line.empty()) {
    ImGui::TextDisabled("no finished sessions yet");
  } else {
    LineChart("progress", {{"score", line, kScoreColour}}, 0.0f, 100.0f, {},
              ImGui::GetContentRegionAvail().x, 110);
    ImGui::TextDisabled("%zu sessions' scores, oldest left", line.size());
  }
  Wrapped(OwnSummary(v));
  ImGui::Separator();
  Routines(v, press);
  ImGui::Separator();
  if (ImGui::Button("Refresh")) press.refresh = true;
  if (!today.result.empty()) {
    ImGui::SameLine();
    ImGui::TextWrapped("%s", today.result.c_str());
  }
  ImGui::End();
}

void EndSessionButton(const TodayState& today, TodayPress& press, float width, float height) {
  ImGui::SetNextWindowPos(ImVec2(width - 10, height - 70), ImGuiCond_Always, ImVec2(1, 1));
  ImGui::Begin("##end", nullptr,
               kFixed | ImGuiWindowFlags_NoTitleBar | ImGuiWindowFlags_AlwaysAutoResize);
  if (ImGui::Button("End session")) press.end = true;
  if (!today.result.empty()) ImGui::TextDisabled("%s", today.result.c_str());
  ImGui::End();
}

void RatingDialog(TodayState& today, TodayPress& press, float width, float height) {
  const float w = std::min(width - 40, 520.0f);
  ImGui::SetNextWindowPos(ImVec2(width * 0.5f, height * 0.5f), ImGuiCond_Always,
                          ImVec2(0.5f, 0.5f));
  ImGui::SetNextWindowSize(ImVec2(w, 0));
  ImGui::Begin("How did it go?", nullptr, kFixed | ImGuiWindowFlags_AlwaysAutoResize);
  ImGui::TextUnformatted("How hard did the session feel? (Borg CR10)");
  ImGui::SetNextItemWidth(-1);
  ImGui::SliderInt("##exertion", &today.exertion, 0, 10, "%d");
  ImGui::TextDisabled("%d: %s", today.exertion, ExertionWords(today.exertion).c_str());
  ImGui::TextUnformatted("Any pain? (0 none, 10 the worst imaginable)");
  ImGui::SetNextItemWidth(-1);
  ImGui::SliderInt("##pain", &today.pain, 0, 10, "%d");
  ImGui::TextDisabled("%d: %s", today.pain, PainWords(today.pain).c_str());
  if (ImGui::Button("Save")) press.rate = std::make_pair(today.exertion, today.pain);
  ImGui::SameLine();
  if (ImGui::Button("Not now")) press.skip = true;
  if (!today.result.empty()) ImGui::TextWrapped("%s", today.result.c_str());
  ImGui::End();
}

}  // namespace emotion::render
