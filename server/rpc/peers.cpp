#include "server/rpc/peers.h"

#include "emotion/v1/channel.h"

namespace emotion::server {

std::shared_ptr<grpc::Channel> Peers::To(const std::string& address) {
  MutexLock lock(mu_);
  if (auto it = channels_.find(address); it != channels_.end()) return it->second;
  if (channels_.size() >= kMaxChannels) channels_.clear();
  // As every client of the server reaches it (the CA or plain text, the keepalives).
  v1::ChannelOptions options;
  options.server = address;
  options.ca_pem = ca_pem_;
  auto channel = v1::OpenChannel(options);
  channels_[address] = channel;
  return channel;
}

}  // namespace emotion::server
