#include "peers.h"

#include "emotion/client/connection.h"

namespace emotion::server {

std::shared_ptr<grpc::Channel> Peers::To(const std::string& address) {
  MutexLock lock(mu_);
  if (auto it = channels_.find(address); it != channels_.end()) return it->second;
  if (channels_.size() >= kMaxChannels) channels_.clear();
  // As every client of the server reaches it (the CA or plain text, the keepalives).
  client::ChannelOptions options;
  options.server = address;
  options.ca_pem = ca_pem_;
  auto channel = client::OpenChannel(options);
  channels_[address] = channel;
  return channel;
}

}  // namespace emotion::server
