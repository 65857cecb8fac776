// The small pieces every reader of a text format here shares (take CSV, MT Manager exports,
// OpenSense files): a field trimmed of blanks, quoted for a message, read as a whole number, and
// the median time step of what was read. Private to emotion_common.
#pragma once

#include <algorithm>
#include <charconv>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "emotion/take.h"

namespace emotion::text {

// Characters of an offending value shown in an error message.
inline constexpr std::size_t kQuoteAtMost = 40;

// Without the spaces, tabs and carriage returns around it.
inline std::string_view Trim(std::string_view s) {
  const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

// The pieces of `text` between the separators, at most `most` + 1 of them (so that one too many
// is seen without splitting a hostile line to its end); by default all of them.
inline std::vector<std::string_view> Split(
    std::string_view text, char separator,
    std::size_t most = std::numeric_limits<std::size_t>::max() - 1) {
  std::vector<std::string_view> pieces;
  while (pieces.size() <= most) {
    const std::size_t at = text.find(separator);
    pieces.push_back(text.substr(0, at));
    if (at == std::string_view::npos) break;
    text.remove_prefix(at + 1);
  }
  return pieces;
}

// 'text' for a message: at most kQuoteAtMost characters (then "..."), control characters as '?'
// so that a hostile file cannot write to the terminal.
inline std::string Quoted(std::string_view text) {
  std::string out(1, '\'');
  const std::size_t shown = std::min(text.size(), kQuoteAtMost);
  for (std::size_t i = 0; i < shown; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    out += c < 0x20 || c == 0x7f ? '?' : text[i];
  }
  out += text.size() > shown ? "...'" : "'";
  return out;
}

// The whole of `text` as a number, as std::from_chars reads it (also with a leading '+');
// nullopt when any of it is not. NaN and infinities come back as such: callers refuse them.
inline std::optional<double> WholeNumber(std::string_view text) {
  if (text.size() > 1 && text[0] == '+' && text[1] != '-') text.remove_prefix(1);
  double v = 0;
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, v);
  if (text.empty() || r.ec != std::errc() || r.ptr != end) return std::nullopt;
  return v;
}

// The median of the positive steps between consecutive frame times; 0 when there is none.
inline double MedianPositiveStep(std::span<const Frame> frames) {
  std::vector<double> steps;
  for (std::size_t i = 1; i < frames.size(); ++i) {
    const double dt = frames[i].time_s - frames[i - 1].time_s;
    if (dt > 0) steps.push_back(dt);
  }
  if (steps.empty()) return 0;
  const std::size_t mid = steps.size() / 2;
  std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(mid), steps.end());
  if (steps.size() % 2 == 1) return steps[mid];
  const double lower =
      *std::max_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(mid));
  return (lower + steps[mid]) / 2;
}

}  // namespace emotion::text
