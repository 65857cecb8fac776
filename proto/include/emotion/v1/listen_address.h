// Whether a listen address keeps to this machine, for the programs that refuse plain text on a
// network (emotion-server and emotion-web without TLS): decided on the addresses the host
// resolves to, never on how its name is spelt ("127.evil.example" is not loopback because it
// starts with "127.").
#pragma once

#include <string>

namespace emotion::v1 {

// The host of HOST:PORT or [V6]:PORT ("" when there is no colon).
std::string HostOfListen(const std::string& host_port);

// True when the host of `host_port` resolves (numerically, /etc/hosts or DNS) to at least one
// address and every one is a loopback address (127.0.0.0/8, ::1, or ::ffff:127.x.y.z). An empty
// or wildcard host, a name that does not resolve, and one with any other address are not.
bool ListensOnLoopbackOnly(const std::string& host_port);

}  // namespace emotion::v1
