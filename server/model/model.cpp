#include "server/model/model.h"

namespace emotion::server {

std::optional<Role> RoleFrom(std::int64_t value) {
  if (value < 1 || value > 3) return std::nullopt;
  return static_cast<Role>(value);
}

std::optional<SessionMode> SessionModeFrom(std::int64_t value) {
  if (value < 1 || value > 4) return std::nullopt;
  return static_cast<SessionMode>(value);
}

std::optional<SessionState> SessionStateFrom(std::int64_t value) {
  if (value < 1 || value > 4) return std::nullopt;
  return static_cast<SessionState>(value);
}

std::optional<SessionKind> SessionKindFrom(std::int64_t value) {
  if (value < 1 || value > 2) return std::nullopt;
  return static_cast<SessionKind>(value);
}

const char* RoleName(Role role) {
  switch (role) {
    case Role::kPlayer:
      return "player";
    case Role::kTherapist:
      return "therapist";
    case Role::kAdmin:
      return "admin";
  }
  return "?";
}

}  // namespace emotion::server
