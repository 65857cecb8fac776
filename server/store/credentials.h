// Passwords and tokens (libsodium). Passwords are kept as crypto_pwhash_str strings (Argon2id,
// with their parameters inside, so a hash made with other limits still verifies); tokens are 32
// random bytes in base64url, and the database keeps only their SHA-256.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "server/model/api_status.h"

namespace emotion::server {

struct PasswordLimits {
  unsigned long long ops = 0;
  std::size_t mem = 0;
  // crypto_pwhash_OPSLIMIT_INTERACTIVE / MEMLIMIT_INTERACTIVE: what a real server uses.
  static PasswordLimits Interactive();
  // The library's minimum: only for tests (--insecure-fast-password-hashing).
  static PasswordLimits Minimum();
};

// sodium_init(), once per process; safe to call from any thread, any number of times.
ApiStatus InitCrypto();

ApiResult<std::string> HashPassword(std::string_view password, const PasswordLimits& limits);
bool VerifyPassword(const std::string& hash, std::string_view password);

// A new bearer token: 256 random bits, base64url without padding (43 characters).
std::string NewToken();
// SHA-256 of the token's text, 32 raw bytes: what the tokens table keys on.
std::string TokenHash(std::string_view token);

}  // namespace emotion::server
