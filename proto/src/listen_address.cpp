#include "emotion/v1/listen_address.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <cstring>

namespace emotion::v1 {

std::string HostOfListen(const std::string& host_port) {
  if (!host_port.empty() && host_port.front() == '[') {
    const auto close = host_port.find(']');
    return close == std::string::npos ? std::string() : host_port.substr(1, close - 1);
  }
  const auto colon = host_port.rfind(':');
  return colon == std::string::npos ? std::string() : host_port.substr(0, colon);
}

bool ListensOnLoopbackOnly(const std::string& host_port) {
  const std::string host = HostOfListen(host_port);
  if (host.empty()) return false;
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (getaddrinfo(host.c_str(), nullptr, &hints, &found) != 0 || found == nullptr) return false;
  bool any = false, all = true;
  for (const addrinfo* a = found; a != nullptr; a = a->ai_next) {
    bool loopback = false;
    if (a->ai_family == AF_INET) {
      const auto* in = reinterpret_cast<const sockaddr_in*>(a->ai_addr);
      loopback = (ntohl(in->sin_addr.s_addr) >> 24) == 127;
    } else if (a->ai_family == AF_INET6) {
      const in6_addr& in6 = reinterpret_cast<const sockaddr_in6*>(a->ai_addr)->sin6_addr;
      loopback =
          IN6_IS_ADDR_LOOPBACK(&in6) || (IN6_IS_ADDR_V4MAPPED(&in6) && in6.s6_addr[12] == 127);
    }
    any = true;
    all = all && loopback;
  }
  freeaddrinfo(found);
  return any && all;
}

}  // namespace emotion::v1
