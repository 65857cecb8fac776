// Small charts drawn with ImGui's draw lists: bars, grouped bars and line curves. Each takes the
// space it is given at the cursor and labels its own axes.
#pragma once

#include <string>
#include <vector>

namespace emotion::render {

struct ChartSeries {
  std::string name;
  std::vector<float> values;
  unsigned colour = 0;  // ImGui packed colour (IM_COL32)
};

// One group of bars per label, one bar per series, values from 0 to y_max.
void GroupedBarChart(const char* id, const std::vector<std::string>& labels,
                     const std::vector<ChartSeries>& series, float y_max, float width,
                     float height);

// Curves over an x axis from 0 to 1 (each series' samples spread evenly), y from y_min to y_max;
// x_ticks label evenly spaced positions 1/n .. n/n, empty for none.
void LineChart(const char* id, const std::vector<ChartSeries>& series, float y_min, float y_max,
               const std::vector<std::string>& x_ticks, float width, float height);

}  // namespace emotion::render
