// The words the command line and the client print for the API's enums, in one place.
#pragma once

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

}  // namespace emotion::v1
