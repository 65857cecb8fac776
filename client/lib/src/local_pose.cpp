#include "emotion/client/local_pose.h"

namespace emotion::client {

std::string LocalPoseKeyFor(std::string_view token, LocalPoseKey side) {
  return TokenKey(token, side == LocalPoseKey::kClient ? "emotion local pose stream: client, v1"
                                                       : "emotion local pose stream: agent, v1");
}

}  // namespace emotion::client
