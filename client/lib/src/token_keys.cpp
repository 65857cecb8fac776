#include "emotion/client/token_keys.h"

#include <sodium.h>

#include <array>
#include <cstdio>

namespace emotion::client {

std::string TokenKey(std::string_view token, std::string_view label) {
  static const int initialised = sodium_init();  // idempotent; the HMAC needs no more than this
  (void)initialised;
  crypto_auth_hmacsha256_state state;
  crypto_auth_hmacsha256_init(&state, reinterpret_cast<const unsigned char*>(token.data()),
                              token.size());
  crypto_auth_hmacsha256_update(&state, reinterpret_cast<const unsigned char*>(label.data()),
                                label.size());
  std::array<unsigned char, crypto_auth_hmacsha256_BYTES> mac{};
  crypto_auth_hmacsha256_final(&state, mac.data());
  std::string hex(mac.size() * 2, '\0');
  for (std::size_t i = 0; i < mac.size(); ++i) std::snprintf(&hex[2 * i], 3, "%02x", mac[i]);
  return hex;
}

bool SameSecret(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

}  // namespace emotion::client
