// Keys derived from a log-in token: HMAC-SHA256 of a fixed label keyed with the token, in hex.
// One proves its holder has the token without sending it (the local pose stream, local_pose.h);
// another ties a form to one sign-in (the web portal's CSRF tokens). Different labels give
// unrelated keys, and none of them gives back the token.
#pragma once

#include <string>
#include <string_view>

namespace emotion::client {

std::string TokenKey(std::string_view token, std::string_view label);

// Equal strings, in time that depends on their lengths only.
bool SameSecret(std::string_view a, std::string_view b);

}  // namespace emotion::client
