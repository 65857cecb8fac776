#include "model/today.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "emotion/programme.h"

namespace emotion::render {
namespace {

std::string Sessions(int n) { return std::to_string(n) + (n == 1 ? " session" : " sessions"); }

std::string Percent(double v) {
  char text[16];
  std::snprintf(text, sizeof text, "%.0f%%", v);
  return text;
}

// Finished sessions' scores, oldest first.
std::vector<double> Scores(const TodayView& v) {
  std::vector<double> scores;
  for (auto it = v.recent.rbegin(); it != v.recent.rend(); ++it) {
    if (std::isfinite(it->score)) scores.push_back(it->score);
  }
  return scores;
}

}  // namespace

std::string DueLine(const TodayView& v) {
  if (!v.prescribed) return "No programme has been prescribed yet.";
  if (!v.in_programme) {
    if (!v.from.empty() && v.today < v.from) return "Your programme starts on " + v.from + ".";
    return "Your programme ended on " + v.until + ".";
  }
  if (v.due_today) return "A session is due today.";
  if (v.left_this_week > 0) {
    return "Nothing is due today; " + Sessions(v.left_this_week) + " more this week.";
  }
  return "This week's sessions are done.";
}

std::string WeekLine(const TodayView& v) {
  if (!v.prescribed) return "";
  return "This week: " + std::to_string(v.done_this_week) + " of " +
         std::to_string(v.due_this_week) + " done (" + Percent(v.week_percent) +
         "). Over four weeks: " + Percent(v.four_weeks_percent) + ".";
}

std::string StreakLine(const TodayView& v) {
  if (v.streak_weeks <= 0) return "";
  return v.streak_weeks == 1
             ? "Last week kept to the programme."
             : std::to_string(v.streak_weeks) + " weeks in a row kept to the programme.";
}

std::vector<float> ProgressLine(const TodayView& v, std::size_t count) {
  const std::vector<double> scores = Scores(v);
  const std::size_t first = scores.size() > count ? scores.size() - count : 0;
  std::vector<float> line;
  line.reserve(scores.size() - first);
  for (std::size_t i = first; i < scores.size(); ++i) line.push_back(static_cast<float>(scores[i]));
  return line;
}

std::string OwnSummary(const TodayView& v) {
  return OwnComparisonSentence(CompareWithOwn(Scores(v)));
}

std::string ExertionWords(int exertion) {
  // Borg's CR10 scale and its anchors (Borg 1998).
  static constexpr const char* kWords[] = {"nothing at all",
                                           "very weak",
                                           "weak",
                                           "moderate",
                                           "somewhat strong",
                                           "strong",
                                           "strong",
                                           "very strong",
                                           "very strong",
                                           "very, very strong",
                                           "extremely strong (maximal)"};
  if (exertion < 0 || exertion > 10) return "";
  return kWords[exertion];
}

std::string PainWords(int pain) {
  // The 0-10 numeric rating scale's usual bands.
  if (pain < 0 || pain > 10) return "";
  if (pain == 0) return "no pain";
  if (pain <= 3) return "mild";
  if (pain <= 6) return "moderate";
  if (pain <= 9) return "severe";
  return "worst pain imaginable";
}

}  // namespace emotion::render
