#include "ui/charts.h"

#include <imgui.h>

#include <algorithm>
#include <cstdio>

namespace emotion::render {
namespace {

constexpr float kLeft = 34.0f;    // room for the y labels
constexpr float kBottom = 20.0f;  // room for the x labels

void Frame(ImDrawList* dl, ImVec2 o, float w, float h, float y_min, float y_max) {
  const ImU32 grid = IM_COL32(160, 170, 185, 90);
  const ImU32 text = IM_COL32(70, 80, 95, 255);
  for (int i = 0; i <= 4; ++i) {
    const float y = o.y + (h - kBottom) * (1.0f - static_cast<float>(i) / 4.0f);
    dl->AddLine(ImVec2(o.x + kLeft, y), ImVec2(o.x + w, y), grid);
    char label[16];
    std::snprintf(label, sizeof label, "%.0f",
                  y_min + (y_max - y_min) * static_cast<float>(i) / 4.0f);
    dl->AddText(ImVec2(o.x, y - 7.0f), text, label);
  }
}

}  // namespace

void GroupedBarChart(const char* id, const std::vector<std::string>& labels,
                     const std::vector<ChartSeries>& series, float y_max, float w, float h) {
  ImGui::PushID(id);
  const ImVec2 o = ImGui::GetCursorScreenPos();
  ImGui::InvisibleButton("chart", ImVec2(w, h));
  ImDrawList* dl = ImGui::GetWindowDrawList();
  Frame(dl, o, w, h, 0.0f, y_max);
  const float plot_w = w - kLeft;
  const float plot_h = h - kBottom;
  const float group_w = labels.empty() ? plot_w : plot_w / static_cast<float>(labels.size());
  const float bar_w = series.empty() ? 0.0f : group_w * 0.8f / static_cast<float>(series.size());
  for (std::size_t g = 0; g < labels.size(); ++g) {
    const float gx = o.x + kLeft + group_w * static_cast<float>(g) + group_w * 0.1f;
    for (std::size_t s = 0; s < series.size(); ++s) {
      if (g >= series[s].values.size()) continue;
      const float v = std::clamp(series[s].values[g], 0.0f, y_max);
      const float x0 = gx + bar_w * static_cast<float>(s);
      dl->AddRectFilled(ImVec2(x0 + 1.0f, o.y + plot_h * (1.0f - v / y_max)),
                        ImVec2(x0 + bar_w - 1.0f, o.y + plot_h), series[s].colour, 2.0f);
    }
    const ImVec2 size = ImGui::CalcTextSize(labels[g].c_str());
    dl->AddText(ImVec2(gx + (group_w * 0.8f - size.x) * 0.5f, o.y + plot_h + 3.0f),
                IM_COL32(70, 80, 95, 255), labels[g].c_str());
  }
  if (ImGui::IsItemHovered() && !labels.empty()) {
    const float mx = ImGui::GetIO().MousePos.x - o.x - kLeft;
    const auto g = static_cast<std::size_t>(
        std::clamp(mx / group_w, 0.0f, static_cast<float>(labels.size() - 1)));
    ImGui::BeginTooltip();
    ImGui::TextUnformatted(labels[g].c_str());
    for (const ChartSeries& s : series) {
      if (g < s.values.size())
        ImGui::Text("%s: %.1f", s.name.c_str(), static_cast<double>(s.values[g]));
    }
    ImGui::EndTooltip();
  }
  ImGui::PopID();
}

void LineChart(const char* id, const std::vector<ChartSeries>& series, float y_min, float y_max,
               const std::vector<std::string>& x_ticks, float w, float h) {
  ImGui::PushID(id);
  const ImVec2 o = ImGui::GetCursorScreenPos();
  ImGui::InvisibleButton("chart", ImVec2(w, h));
  ImDrawList* dl = ImGui::GetWindowDrawList();
  Frame(dl, o, w, h, y_min, y_max);
  const float plot_w = w - kLeft;
  const float plot_h = h - kBottom;
  const float span = y_max > y_min ? y_max - y_min : 1.0f;
  for (std::size_t i = 0; i < x_ticks.size(); ++i) {
    const float x =
        o.x + kLeft + plot_w * static_cast<float>(i + 1) / static_cast<float>(x_ticks.size());
    dl->AddLine(ImVec2(x, o.y), ImVec2(x, o.y + plot_h), IM_COL32(160, 170, 185, 60));
    const ImVec2 size = ImGui::CalcTextSize(x_ticks[i].c_str());
    dl->AddText(ImVec2(x - size.x * 0.5f, o.y + plot_h + 3.0f), IM_COL32(70, 80, 95, 255),
                x_ticks[i].c_str());
  }
  for (const ChartSeries& s : series) {
    if (s.values.size() < 2) {
      if (s.values.size() == 1) {
        const float y =
            o.y + plot_h * (1.0f - std::clamp((s.values[0] - y_min) / span, 0.0f, 1.0f));
        dl->AddCircleFilled(ImVec2(o.x + kLeft + plot_w * 0.5f, y), 4.0f, s.colour);
      }
      continue;
    }
    std::vector<ImVec2> points;
    for (std::size_t i = 0; i < s.values.size(); ++i) {
      const float x =
          o.x + kLeft + plot_w * static_cast<float>(i) / static_cast<float>(s.values.size() - 1);
      const float y = o.y + plot_h * (1.0f - std::clamp((s.values[i] - y_min) / span, 0.0f, 1.0f));
      points.emplace_back(x, y);
    }
    dl->AddPolyline(points.data(), static_cast<int>(points.size()), s.colour, 0, 2.0f);
  }
  ImGui::PopID();
}

}  // namespace emotion::render
