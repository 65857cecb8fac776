// The words the command line and the client print for the API's enums, in one place.
#pragma once

#include <array>
#include <string>

#include "emotion/v1/programme.pb.h"
#include "emotion/v1/types.pb.h"

namespace emotion::v1 {

inline const char* RoleName(Role r) {
  switch (r) {
    case ROLE_PLAYER:
      return "player";
    case ROLE_THERAPIST:
      return "therapist";
    case ROLE_ADMIN:
      return "admin";
    default:
      return "?";
  }
}

inline const char* SessionStateName(SessionState s) {
  switch (s) {
    case SESSION_STATE_ACTIVE:
      return "active";
    case SESSION_STATE_INTERRUPTED:
      return "interrupted";
    case SESSION_STATE_FINISHED:
      return "finished";
    case SESSION_STATE_ENDED:
      return "ended";
    default:
      return "?";
  }
}

inline const char* SessionModeName(SessionMode m) {
  switch (m) {
    case SESSION_MODE_CALIBRATE:
      return "calibrate";
    case SESSION_MODE_EXPERT_PLAYBACK:
      return "expert";
    case SESSION_MODE_LIVE:
      return "live";
    case SESSION_MODE_PLAYER_PLAYBACK:
      return "playback";
    default:
      return "?";
  }
}

// The days of the week, 1 Monday to 7 Sunday (ISO 8601): as emotionctl's --days takes them, and
// as the portal shows them.
inline constexpr std::array<const char*, 7> kDayFlags = {"mon", "tue", "wed", "thu",
                                                         "fri", "sat", "sun"};
inline constexpr std::array<const char*, 7> kDayTitles = {"Mon", "Tue", "Wed", "Thu",
                                                          "Fri", "Sat", "Sun"};
enum class DayWords { kFlags, kTitles };

// How often a prescription asks: "3 sessions a week", "1 session a week", or the given days,
// "on mon,wed,fri" (kFlags, as --days takes them again) or "on Mon, Wed, Fri" (kTitles).
inline std::string FrequencyText(const Prescription& p, DayWords words) {
  if (p.days_size() == 0) {
    return std::to_string(p.times_per_week()) +
           (p.times_per_week() == 1 ? " session a week" : " sessions a week");
  }
  const bool flags = words == DayWords::kFlags;
  std::string days;
  for (std::uint32_t d : p.days()) {
    if (d < 1 || d > 7) continue;
    if (!days.empty()) days += flags ? "," : ", ";
    days += (flags ? kDayFlags : kDayTitles)[d - 1];
  }
  return "on " + days;
}

}  // namespace emotion::v1
