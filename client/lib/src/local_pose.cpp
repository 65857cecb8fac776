#include "emotion/client/local_pose.h"

#include <sodium.h>

#include <array>
#include <cstdio>

namespace emotion::client {

std::string LocalPoseKeyFor(std::string_view token, LocalPoseKey side) {
  return TokenKey(token, side == LocalPoseKey::kClient ? "emotion local pose stream: client, v1"
                                                       : "emotion local pose stream: agent, v1");
}

std::string LocalPoseProof(std::string_view token, LocalPoseKey side, std::string_view agent_nonce,
                           std::string_view client_nonce) {
  // Both nonces have a fixed length, so the label is unambiguous.
  return TokenKey(LocalPoseKeyFor(token, side),
                  "nonces " + std::string(agent_nonce) + " " + std::string(client_nonce));
}

std::string NewLocalPoseNonce() {
  static const int initialised = sodium_init();  // idempotent
  (void)initialised;
  std::array<unsigned char, 32> bytes{};
  randombytes_buf(bytes.data(), bytes.size());
  std::string hex(bytes.size() * 2, '\0');
  for (std::size_t i = 0; i < bytes.size(); ++i) std::snprintf(&hex[2 * i], 3, "%02x", bytes[i]);
  return hex;
}

bool IsLocalPoseNonce(std::string_view text) {
  if (text.size() != 64) return false;
  for (char c : text) {
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  }
  return true;
}

}  // namespace emotion::client
