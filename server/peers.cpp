#include "peers.h"

namespace emotion::server {

std::shared_ptr<grpc::Channel> Peers::To(const std::string& address) {
  MutexLock lock(mu_);
  if (auto it = channels_.find(address); it != channels_.end()) return it->second;
  if (channels_.size() >= kMaxChannels) channels_.clear();
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (!ca_pem_.empty()) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = ca_pem_;
    credentials = grpc::SslCredentials(ssl);
  }
  auto channel = grpc::CreateChannel(address, credentials);
  channels_[address] = channel;
  return channel;
}

}  // namespace emotion::server
